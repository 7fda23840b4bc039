//! The `bev` query decoder (docs/design.md §7, step 4). Each layer samples the BEV memory at each
//! query's ground reference, lets the queries attend to each other with a sine encoding of the
//! reference as positional part, and applies an FFN; the heads then refine the reference.
use super::attention::MultiheadAttention;
use super::bev::BevGrid;
use super::config::ModelConfig;
use super::transformer::{layer_norm, FeedForward};
use tch::{nn, Tensor};

/// Bilinear samples of memory [1, d, rows, columns] at normalized points [Q, 2] → [Q, d].
pub fn sample_memory(memory: &Tensor, bev: &BevGrid, points: &Tensor) -> Tensor {
    let grid = bev
        .sample_coordinates(points)
        .view([1, 1, -1, 2])
        .to_kind(memory.kind());
    memory
        .grid_sampler_2d(&grid, 0, 0, false)
        .squeeze_dim(0)
        .squeeze_dim(1)
        .transpose(0, 1)
}

#[derive(Debug)]
pub struct BevDecoderLayer {
    sample_proj: nn::Linear,
    self_attn: MultiheadAttention,
    ffn: FeedForward,
    norm1: nn::LayerNorm,
    norm2: nn::LayerNorm,
    norm3: nn::LayerNorm,
    dropout: f64,
}

impl BevDecoderLayer {
    pub fn new(vs: &nn::Path, config: &ModelConfig) -> Self {
        let d = config.d_model;
        Self {
            sample_proj: nn::linear(vs / "sample_proj", d, d, Default::default()),
            self_attn: MultiheadAttention::new(vs / "self_attn", d, config.heads, config.dropout),
            ffn: FeedForward::new(vs, d, config.ffn_dim, config.dropout),
            norm1: layer_norm(vs / "norm1", d),
            norm2: layer_norm(vs / "norm2", d),
            norm3: layer_norm(vs / "norm3", d),
            dropout: config.dropout,
        }
    }

    /// tgt, query_pos [Q, d]; sampled [Q, d] = the memory at each query's reference.
    pub fn forward_t(
        &self,
        tgt: &Tensor,
        sampled: &Tensor,
        query_pos: &Tensor,
        train: bool,
    ) -> Tensor {
        let tgt = (tgt
            + sampled
                .apply(&self.sample_proj)
                .dropout(self.dropout, train))
        .apply(&self.norm1);
        let q = (&tgt + query_pos).unsqueeze(0);
        let attended = self
            .self_attn
            .forward(&q, &q, &tgt.unsqueeze(0), train)
            .squeeze_dim(0);
        let tgt = (&tgt + attended.dropout(self.dropout, train)).apply(&self.norm2);
        let fed = self.ffn.forward_t(&tgt, train);
        (&tgt + fed.dropout(self.dropout, train)).apply(&self.norm3)
    }
}
