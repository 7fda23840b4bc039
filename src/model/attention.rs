//! Multi-head attention with PyTorch's `nn.MultiheadAttention` parameters and arithmetic, so
//! DETR's `in_proj_weight` / `out_proj` load unchanged.
use super::init::xavier_uniform;
use tch::{nn, Tensor};

#[derive(Debug)]
pub struct MultiheadAttention {
    in_proj_weight: Tensor,
    in_proj_bias: Tensor,
    out_proj: nn::Linear,
    heads: i64,
    dropout: f64,
}

impl MultiheadAttention {
    pub fn new(vs: nn::Path, d_model: i64, heads: i64, dropout: f64) -> Self {
        let in_proj_weight = vs.var(
            "in_proj_weight",
            &[3 * d_model, d_model],
            xavier_uniform(d_model, 3 * d_model),
        );
        let in_proj_bias = vs.zeros("in_proj_bias", &[3 * d_model]);
        let out_proj = nn::linear(
            &vs / "out_proj",
            d_model,
            d_model,
            nn::LinearConfig {
                ws_init: xavier_uniform(d_model, d_model),
                bs_init: Some(nn::Init::Const(0.0)),
                bias: true,
            },
        );
        Self {
            in_proj_weight,
            in_proj_bias,
            out_proj,
            heads,
            dropout,
        }
    }

    /// query [B, Lq, d], key and value [B, Lk, d] → [B, Lq, d].
    pub fn forward(&self, query: &Tensor, key: &Tensor, value: &Tensor, train: bool) -> Tensor {
        let d = query.size()[2];
        let head_dim = d / self.heads;
        let weights = self.in_proj_weight.chunk(3, 0);
        let biases = self.in_proj_bias.chunk(3, 0);
        let split_heads = |x: Tensor| {
            let (b, l) = (x.size()[0], x.size()[1]);
            x.view([b, l, self.heads, head_dim]).transpose(1, 2)
        };
        let q =
            split_heads(query.linear(&weights[0], Some(&biases[0])) * (head_dim as f64).powf(-0.5));
        let k = split_heads(key.linear(&weights[1], Some(&biases[1])));
        let v = split_heads(value.linear(&weights[2], Some(&biases[2])));
        let attention = q
            .matmul(&k.transpose(-2, -1))
            .softmax(-1, q.kind())
            .dropout(self.dropout, train);
        let (b, lq) = (query.size()[0], query.size()[1]);
        let context = attention
            .matmul(&v)
            .transpose(1, 2)
            .contiguous()
            .view([b, lq, d]);
        context.apply(&self.out_proj)
    }
}
