//! The BEV encoder (docs/design.md §7, `bev` step 2): the lifted heights mixed to d by a 1×1 conv,
//! then dilated 3×3 conv-BN-ReLU layers that widen the ground context cheaply.
use super::conv_bn_relu::ConvBnRelu;
use tch::{nn, Tensor};

#[derive(Debug)]
pub struct BevEncoder {
    input_proj: nn::Conv2D,
    layers: Vec<ConvBnRelu>,
}

impl BevEncoder {
    /// `vs` is `bev`; `lifted_channels` = heights × backbone channels.
    pub fn new(vs: &nn::Path, lifted_channels: i64, d_model: i64, dilations: &[i64]) -> Self {
        Self {
            input_proj: nn::conv2d(
                vs / "input_proj",
                lifted_channels,
                d_model,
                1,
                Default::default(),
            ),
            layers: dilations
                .iter()
                .enumerate()
                .map(|(i, &dilation)| {
                    ConvBnRelu::new(
                        vs / "encoder" / "layers" / i,
                        d_model,
                        d_model,
                        1,
                        dilation,
                        false,
                    )
                })
                .collect(),
        }
    }

    /// Folds each layer's batch norm into its conv, for inference in `kind`.
    pub fn fold_batch_norm(&mut self, kind: tch::Kind) {
        for layer in &mut self.layers {
            layer.fold_batch_norm(kind);
        }
    }

    /// [1, Z·C, rows, columns] → memory [1, d, rows, columns].
    pub fn forward_t(&self, lifted: &Tensor, train: bool) -> Tensor {
        let x = lifted.apply(&self.input_proj).relu();
        self.layers
            .iter()
            .fold(x, |x, layer| layer.forward_t(&x, train))
    }
}
