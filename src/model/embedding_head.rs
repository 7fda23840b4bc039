//! The re-identification head (docs/design.md §7, `bev` step 5; EarlyBird): a per-cell
//! embedding of who stands there, trained so that one person's embeddings agree across time,
//! cameras and colour casts and two people's differ. It reads the BEV memory and, when the
//! config lifts them, the cell's colours (`colour_lift.rs`). Compared by cosine.
use tch::{nn, Tensor};

/// Channels the lifted colours are projected to before they join the memory.
const COLOUR_WIDTH: i64 = 32;

#[derive(Debug)]
pub struct EmbeddingHead {
    colours: Option<nn::Conv2D>,
    shared: nn::Conv2D,
    out: nn::Conv2D,
}

impl EmbeddingHead {
    /// `vs` is `bev.embedding`; `colour_channels` 0 when no colours are lifted.
    pub fn new(vs: &nn::Path, d_model: i64, dim: i64, colour_channels: i64) -> Self {
        let colours = (colour_channels > 0).then(|| {
            nn::conv2d(
                vs / "colours",
                colour_channels,
                COLOUR_WIDTH,
                1,
                Default::default(),
            )
        });
        let input = d_model + if colours.is_some() { COLOUR_WIDTH } else { 0 };
        Self {
            colours,
            shared: nn::conv2d(
                vs / "shared",
                input,
                d_model,
                3,
                nn::ConvConfig {
                    padding: 1,
                    ..Default::default()
                },
            ),
            out: nn::conv2d(vs / "out", d_model, dim, 1, Default::default()),
        }
    }

    /// memory [1, d, rows, columns] (and the lifted colours [1, 3·Z, rows, columns] when the
    /// head reads them) → [E, rows, columns], not normalized.
    pub fn forward(&self, memory: &Tensor, colours: Option<&Tensor>) -> Tensor {
        let x = match (&self.colours, colours) {
            (Some(project), Some(colours)) => {
                let colours = colours.to_kind(memory.kind()).apply(project).relu();
                Tensor::cat(&[memory, &colours], 1)
            }
            _ => memory.shallow_clone(),
        };
        x.apply(&self.shared).relu().apply(&self.out).squeeze_dim(0)
    }
}
