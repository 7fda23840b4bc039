//! DETR's post-norm transformer (`global`, docs/design.md §7) with DETR's parameter names: the encoder
//! attends over the tokens of all cameras, the decoder's queries cross-attend to all of them.
use super::attention::MultiheadAttention;
use super::config::ModelConfig;
use super::init::xavier_uniform;
use tch::{nn, Tensor};

fn xavier_linear(vs: nn::Path, c_in: i64, c_out: i64) -> nn::Linear {
    nn::linear(
        vs,
        c_in,
        c_out,
        nn::LinearConfig {
            ws_init: xavier_uniform(c_in, c_out),
            ..Default::default()
        },
    )
}

/// DETR's FFN: linear2(dropout(relu(linear1(x)))).
#[derive(Debug)]
pub struct FeedForward {
    linear1: nn::Linear,
    linear2: nn::Linear,
    dropout: f64,
}

impl FeedForward {
    /// `vs` is the layer; parameters are `linear1` and `linear2` as in DETR.
    pub fn new(vs: &nn::Path, d_model: i64, ffn_dim: i64, dropout: f64) -> Self {
        Self {
            linear1: xavier_linear(vs / "linear1", d_model, ffn_dim),
            linear2: xavier_linear(vs / "linear2", ffn_dim, d_model),
            dropout,
        }
    }

    pub fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        xs.apply(&self.linear1)
            .relu()
            .dropout(self.dropout, train)
            .apply(&self.linear2)
    }
}

pub fn layer_norm(vs: nn::Path, d_model: i64) -> nn::LayerNorm {
    nn::layer_norm(vs, vec![d_model], Default::default())
}

#[derive(Debug)]
pub struct EncoderLayer {
    self_attn: MultiheadAttention,
    ffn: FeedForward,
    norm1: nn::LayerNorm,
    norm2: nn::LayerNorm,
    dropout: f64,
}

impl EncoderLayer {
    pub fn new(vs: &nn::Path, config: &ModelConfig) -> Self {
        let d = config.d_model;
        Self {
            self_attn: MultiheadAttention::new(vs / "self_attn", d, config.heads, config.dropout),
            ffn: FeedForward::new(vs, d, config.ffn_dim, config.dropout),
            norm1: layer_norm(vs / "norm1", d),
            norm2: layer_norm(vs / "norm2", d),
            dropout: config.dropout,
        }
    }

    /// src, pos [B, S, d]; q = k = src + pos, value = src.
    pub fn forward_t(&self, src: &Tensor, pos: &Tensor, train: bool) -> Tensor {
        let q = src + pos;
        let attended = self.self_attn.forward(&q, &q, src, train);
        let src = (src + attended.dropout(self.dropout, train)).apply(&self.norm1);
        let fed = self.ffn.forward_t(&src, train);
        (&src + fed.dropout(self.dropout, train)).apply(&self.norm2)
    }
}

#[derive(Debug)]
pub struct DecoderLayer {
    self_attn: MultiheadAttention,
    multihead_attn: MultiheadAttention,
    ffn: FeedForward,
    norm1: nn::LayerNorm,
    norm2: nn::LayerNorm,
    norm3: nn::LayerNorm,
    dropout: f64,
}

impl DecoderLayer {
    pub fn new(vs: &nn::Path, config: &ModelConfig) -> Self {
        let d = config.d_model;
        Self {
            self_attn: MultiheadAttention::new(vs / "self_attn", d, config.heads, config.dropout),
            multihead_attn: MultiheadAttention::new(
                vs / "multihead_attn",
                d,
                config.heads,
                config.dropout,
            ),
            ffn: FeedForward::new(vs, d, config.ffn_dim, config.dropout),
            norm1: layer_norm(vs / "norm1", d),
            norm2: layer_norm(vs / "norm2", d),
            norm3: layer_norm(vs / "norm3", d),
            dropout: config.dropout,
        }
    }

    /// tgt, query_pos [B, Q, d]; memory, pos [B, S, d].
    pub fn forward_t(
        &self,
        tgt: &Tensor,
        memory: &Tensor,
        pos: &Tensor,
        query_pos: &Tensor,
        train: bool,
    ) -> Tensor {
        let q = tgt + query_pos;
        let attended = self.self_attn.forward(&q, &q, tgt, train);
        let tgt = (tgt + attended.dropout(self.dropout, train)).apply(&self.norm1);
        let crossed =
            self.multihead_attn
                .forward(&(&tgt + query_pos), &(memory + pos), memory, train);
        let tgt = (&tgt + crossed.dropout(self.dropout, train)).apply(&self.norm2);
        let fed = self.ffn.forward_t(&tgt, train);
        (&tgt + fed.dropout(self.dropout, train)).apply(&self.norm3)
    }
}

#[derive(Debug)]
pub struct Transformer {
    encoder: Vec<EncoderLayer>,
    decoder: Vec<DecoderLayer>,
    decoder_norm: nn::LayerNorm,
}

impl Transformer {
    /// `vs` is `transformer`.
    pub fn new(vs: &nn::Path, config: &ModelConfig) -> Self {
        let encoder = (0..config.encoder_layers)
            .map(|i| EncoderLayer::new(&(vs / "encoder" / "layers" / i), config))
            .collect();
        let decoder = (0..config.decoder_layers)
            .map(|i| DecoderLayer::new(&(vs / "decoder" / "layers" / i), config))
            .collect();
        Self {
            encoder,
            decoder,
            decoder_norm: layer_norm(vs / "decoder" / "norm", config.d_model),
        }
    }

    /// src, pos [B, S, d] → memory [B, S, d] (post-norm: no final encoder norm, as DETR).
    pub fn encode(&self, src: &Tensor, pos: &Tensor, train: bool) -> Tensor {
        self.encoder.iter().fold(src.shallow_clone(), |x, layer| {
            layer.forward_t(&x, pos, train)
        })
    }

    /// Every decoder layer's output after the shared final norm (DETR's intermediate outputs).
    pub fn decode(
        &self,
        tgt: &Tensor,
        memory: &Tensor,
        pos: &Tensor,
        query_pos: &Tensor,
        train: bool,
    ) -> Vec<Tensor> {
        let mut x = tgt.shallow_clone();
        self.decoder
            .iter()
            .map(|layer| {
                x = layer.forward_t(&x, memory, pos, query_pos, train);
                x.apply(&self.decoder_norm)
            })
            .collect()
    }
}
