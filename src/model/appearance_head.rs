//! The learned appearance (docs/design.md §7, "Appearance head"): a small CNN that embeds each
//! camera's crop of a detection (`appearance::view_crops`), trained so that one person's
//! crops agree across time, cameras and colour casts and two people's differ. A detection's
//! embedding is the mean of its crops', weighted by how much of each its camera shows.
//! Compared by cosine, it takes the place of the BEV embedding head's in `sort-heatmap`.
use super::association_maps::normalize;
use crate::appearance::view_crops::{ViewCrops, CROP_CHANNELS, CROP_COLUMNS, CROP_ROWS};
use serde::{Deserialize, Serialize};
use tch::{nn, nn::Module, Device, Kind, Tensor};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AppearanceConfig {
    /// Embedding dimensions.
    pub dim: i64,
    /// Channels of the first convolution; each later one doubles them.
    pub width: i64,
}

impl Default for AppearanceConfig {
    fn default() -> Self {
        Self { dim: 64, width: 32 }
    }
}

#[derive(Debug)]
pub struct AppearanceHead {
    convs: [nn::Conv2D; 3],
    out: nn::Linear,
}

impl AppearanceHead {
    /// `vs` is `appearance`.
    pub fn new(vs: &nn::Path, config: &AppearanceConfig) -> Self {
        let w = config.width;
        let conv = |name: &str, from: i64, to: i64| {
            let padded = nn::ConvConfig {
                padding: 1,
                ..Default::default()
            };
            nn::conv2d(vs / name, from, to, 3, padded)
        };
        // Two 2× poolings: the last conv sees a (rows / 4) × (columns / 4) grid, flattened
        // so that the embedding knows the torso from the legs.
        let cells = (CROP_ROWS / 4 * (CROP_COLUMNS / 4)) as i64;
        Self {
            convs: [
                conv("conv1", CROP_CHANNELS as i64, w),
                conv("conv2", w, 2 * w),
                conv("conv3", 2 * w, 4 * w),
            ],
            out: nn::linear(vs / "out", 4 * w * cells, config.dim, Default::default()),
        }
    }

    /// crops [N, CROP_CHANNELS, CROP_ROWS, CROP_COLUMNS] → [N, dim], unit length.
    pub fn forward(&self, crops: &Tensor) -> Tensor {
        let [c1, c2, c3] = &self.convs;
        let x = crops
            .apply(c1)
            .relu()
            .max_pool2d([2, 2], [2, 2], [0, 0], [1, 1], false);
        let x = x
            .apply(c2)
            .relu()
            .max_pool2d([2, 2], [2, 2], [0, 0], [1, 1], false);
        let x = x.apply(c3).relu().flatten(1, -1);
        normalize(&self.out.forward(&x))
    }

    /// The embedding of each of `detections` detections from its crops: `None` for one that
    /// no camera shows.
    pub fn embed(
        &self,
        crops: &ViewCrops,
        detections: usize,
        device: Device,
    ) -> Vec<Option<Vec<f32>>> {
        let mut embeddings = vec![None; detections];
        if crops.is_empty() {
            return embeddings;
        }
        // One thread: the convs are tiny, and their many short parallel regions stall for
        // whole time slices when another process or the decode pool holds a core (a median
        // 136 ms against 5 ms for 50 crops, measured beside a busy process on 2 cores).
        let threads = tch::get_num_threads();
        tch::set_num_threads(1);
        let per_crop = self.forward(&crops.to_tensor().to_device(device));
        tch::set_num_threads(threads);
        let weights = Tensor::from_slice(&crops.shown)
            .to_device(device)
            .unsqueeze(1);
        let owners = Tensor::from_slice(
            &crops
                .detection
                .iter()
                .map(|&d| d as i64)
                .collect::<Vec<_>>(),
        )
        .to_device(device);
        let sums = Tensor::zeros(
            [detections as i64, per_crop.size()[1]],
            (Kind::Float, device),
        )
        .index_add(0, &owners, &(per_crop * weights));
        let sums = normalize(&sums).to_device(Device::Cpu).contiguous();
        let dim = sums.size()[1] as usize;
        let flat = Vec::<f32>::try_from(sums.flatten(0, -1)).expect("embeddings are flat floats");
        for &d in &crops.detection {
            embeddings[d] = Some(flat[d * dim..(d + 1) * dim].to_vec());
        }
        embeddings
    }
}
