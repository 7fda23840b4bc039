//! The re-identification head (docs/design.md §7, `bev` step 5; EarlyBird): a per-cell
//! embedding of who stands there, trained so that one person's embeddings agree across time,
//! cameras and colour casts and two people's differ. Compared by cosine.
use tch::{nn, Tensor};

#[derive(Debug)]
pub struct EmbeddingHead {
    shared: nn::Conv2D,
    out: nn::Conv2D,
}

impl EmbeddingHead {
    /// `vs` is `bev.embedding`.
    pub fn new(vs: &nn::Path, d_model: i64, dim: i64) -> Self {
        Self {
            shared: nn::conv2d(
                vs / "shared",
                d_model,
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

    /// memory [1, d, rows, columns] → [E, rows, columns], not normalized.
    pub fn forward(&self, memory: &Tensor) -> Tensor {
        memory
            .apply(&self.shared)
            .relu()
            .apply(&self.out)
            .squeeze_dim(0)
    }
}
