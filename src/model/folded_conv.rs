//! A convolution with its batch norm folded in, for inference: BN in eval mode is an
//! affine map per output channel, so w' = w·γ/√(σ²+ε) and b' = β − μ·γ/√(σ²+ε) compute the
//! same values in one pass instead of three (conv, BN, then ReLU over the whole map again).
use super::memory_format::to_channels_last;
use super::norm::BatchNorm2d;
use tch::{nn, Kind, Tensor};

#[derive(Debug)]
pub struct FoldedConv {
    weight: Tensor,
    bias: Tensor,
    stride: i64,
    padding: i64,
    dilation: i64,
    groups: i64,
}

impl FoldedConv {
    /// Folds in fp32 and only then converts to `kind`, so the fold adds no rounding of its own.
    pub fn new(
        conv: &nn::Conv2D,
        bn: &BatchNorm2d,
        stride: i64,
        padding: i64,
        dilation: i64,
        groups: i64,
        kind: Kind,
    ) -> Self {
        tch::no_grad(|| {
            let (scale, shift) = bn.affine();
            let weight = conv.ws.to_kind(Kind::Float) * scale.view([-1, 1, 1, 1]);
            let bias = match &conv.bs {
                Some(b) => b.to_kind(Kind::Float) * &scale + shift,
                None => shift,
            };
            Self {
                weight: to_channels_last(&weight.to_kind(kind)),
                bias: bias.to_kind(kind),
                stride,
                padding,
                dilation,
                groups,
            }
        })
    }

    /// conv + BN, then ReLU in place.
    pub fn forward_relu(&self, xs: &Tensor) -> Tensor {
        xs.conv2d(
            &self.weight,
            Some(&self.bias),
            [self.stride; 2],
            [self.padding; 2],
            [self.dilation; 2],
            self.groups,
        )
        .relu_()
    }
}
