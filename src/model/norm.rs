//! Batch-norm with torchvision's parameter names, optionally frozen as DETR's `FrozenBatchNorm2d`
//! (fixed statistics and affine terms, so fine-tuning from pretrained weights keeps them).
use tch::{nn, Tensor};

const EPS: f64 = 1e-5;
const MOMENTUM: f64 = 0.1;

#[derive(Debug)]
pub struct BatchNorm2d {
    weight: Tensor,
    bias: Tensor,
    running_mean: Tensor,
    running_var: Tensor,
    frozen: bool,
}

impl BatchNorm2d {
    pub fn new(vs: nn::Path, channels: i64, frozen: bool) -> Self {
        let (weight, bias) = if frozen {
            (
                vs.ones_no_train("weight", &[channels]),
                vs.zeros_no_train("bias", &[channels]),
            )
        } else {
            (
                vs.ones("weight", &[channels]),
                vs.zeros("bias", &[channels]),
            )
        };
        Self {
            weight,
            bias,
            running_mean: vs.zeros_no_train("running_mean", &[channels]),
            running_var: vs.ones_no_train("running_var", &[channels]),
            frozen,
        }
    }

    /// Eval mode as (scale, shift) per channel, in fp32: y = x·scale + shift.
    pub fn affine(&self) -> (Tensor, Tensor) {
        let scale = self.weight.to_kind(tch::Kind::Float)
            / (self.running_var.to_kind(tch::Kind::Float) + EPS).sqrt();
        let shift = self.bias.to_kind(tch::Kind::Float)
            - self.running_mean.to_kind(tch::Kind::Float) * &scale;
        (scale, shift)
    }

    pub fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        Tensor::batch_norm(
            xs,
            Some(&self.weight),
            Some(&self.bias),
            Some(&self.running_mean),
            Some(&self.running_var),
            train && !self.frozen,
            MOMENTUM,
            EPS,
            false,
        )
    }
}
