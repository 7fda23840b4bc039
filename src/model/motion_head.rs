//! The motion head (docs/design.md §7, `bev` step 5; TrackTacular): from this step's and an
//! earlier step's motion features, and the gap between them, each cell's offset to where the
//! person standing there was at the earlier step. A session keeps its motion features (a 1×1
//! projection of the BEV memory, a fraction of its channels) for the next step.
use tch::{nn, Tensor};

#[derive(Debug)]
pub struct MotionHead {
    features: nn::Conv2D,
    layers: Vec<nn::Conv2D>,
    offset: nn::Conv2D,
    max_gap: f64,
}

/// Dilations of the head's 3×3 layers: a receptive field of 7 cells each way, farther than
/// a person walks in `max_gap` steps at 0.5 m cells.
const DILATIONS: [i64; 3] = [1, 2, 4];
const WIDTH: i64 = 64;

impl MotionHead {
    /// `vs` is `bev.motion`; `channels` of motion features from the d-channel memory.
    pub fn new(vs: &nn::Path, d_model: i64, channels: i64, max_gap: i64) -> Self {
        let mut input = 2 * channels + 1;
        let layers = DILATIONS
            .iter()
            .enumerate()
            .map(|(i, &dilation)| {
                let conv = nn::conv2d(
                    vs / "layers" / i,
                    input,
                    WIDTH,
                    3,
                    nn::ConvConfig {
                        padding: dilation,
                        dilation,
                        ..Default::default()
                    },
                );
                input = WIDTH;
                conv
            })
            .collect();
        Self {
            features: nn::conv2d(vs / "features", d_model, channels, 1, Default::default()),
            layers,
            offset: nn::conv2d(vs / "offset", WIDTH, 2, 1, Default::default()),
            max_gap: max_gap as f64,
        }
    }

    /// memory [1, d, rows, columns] → the motion features [1, m, rows, columns].
    pub fn features(&self, memory: &Tensor) -> Tensor {
        memory.apply(&self.features)
    }

    /// [2, rows, columns]: per cell, (dx, dy) in cells from the cell's person to their
    /// position `gap` steps before, from this step's `current` and that step's `previous`
    /// motion features.
    /// A gap past `max_gap` (a client that fell behind) is read as `max_gap`: the head was
    /// trained on no longer, and the tracker's Kalman filter predicts the rest.
    pub fn forward(&self, current: &Tensor, previous: &Tensor, gap: f64) -> Tensor {
        let gap = gap.clamp(1.0, self.max_gap);
        let gap_channel = current.narrow(1, 0, 1).ones_like() * (gap / self.max_gap);
        let x = Tensor::cat(&[current, previous, &gap_channel], 1);
        let x = self.layers.iter().fold(x, |x, layer| x.apply(layer).relu());
        x.apply(&self.offset).squeeze_dim(0)
    }
}
