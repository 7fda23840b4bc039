//! Conv-BN-ReLU, the unit of the light CNNs and the BEV encoder: a plain, depthwise or
//! pointwise convolution without bias, its batch norm, then ReLU; folded into one conv for
//! inference (`folded_conv.rs`).
use super::folded_conv::FoldedConv;
use super::norm::BatchNorm2d;
use tch::{nn, Kind, Tensor};

/// torchvision's conv init: Kaiming normal, fan-out, ReLU gain.
pub const CONV_INIT: nn::Init = nn::Init::Kaiming {
    dist: nn::init::NormalOrUniform::Normal,
    fan: nn::init::FanInOut::FanOut,
    non_linearity: nn::init::NonLinearity::ReLU,
};

/// A convolution's kernel, stride, dilation and groups; padding keeps the size ("same").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConvShape {
    pub kernel: i64,
    pub stride: i64,
    pub dilation: i64,
    pub groups: i64,
}

impl ConvShape {
    /// A plain 3×3 convolution.
    pub fn square(stride: i64, dilation: i64) -> Self {
        Self {
            kernel: 3,
            stride,
            dilation,
            groups: 1,
        }
    }

    /// A 3×3 convolution of each channel on its own (MobileNet's depthwise conv).
    pub fn depthwise(channels: i64, stride: i64) -> Self {
        Self {
            groups: channels,
            ..Self::square(stride, 1)
        }
    }

    /// A 1×1 convolution: mixes channels, nothing spatial.
    pub fn pointwise() -> Self {
        Self {
            kernel: 1,
            ..Self::square(1, 1)
        }
    }

    fn padding(&self) -> i64 {
        self.dilation * (self.kernel / 2)
    }
}

/// A bias-free convolution with torchvision's init.
pub fn conv(vs: nn::Path, c_in: i64, c_out: i64, shape: ConvShape) -> nn::Conv2D {
    nn::conv2d(
        vs,
        c_in,
        c_out,
        shape.kernel,
        nn::ConvConfig {
            stride: shape.stride,
            padding: shape.padding(),
            dilation: shape.dilation,
            groups: shape.groups,
            bias: false,
            ws_init: CONV_INIT,
            ..Default::default()
        },
    )
}

/// A convolution, batch-norm and ReLU, as `conv` / `bn` sub-modules.
#[derive(Debug)]
pub struct ConvBnRelu {
    conv: nn::Conv2D,
    bn: BatchNorm2d,
    shape: ConvShape,
    /// Inference only (`fold_batch_norm`): the conv and BN as one conv, in the compute kind.
    folded: Option<FoldedConv>,
}

impl ConvBnRelu {
    /// A plain 3×3 conv-BN-ReLU.
    pub fn new(
        vs: nn::Path,
        c_in: i64,
        c_out: i64,
        stride: i64,
        dilation: i64,
        frozen: bool,
    ) -> Self {
        Self::with_shape(vs, c_in, c_out, ConvShape::square(stride, dilation), frozen)
    }

    pub fn with_shape(vs: nn::Path, c_in: i64, c_out: i64, shape: ConvShape, frozen: bool) -> Self {
        Self {
            conv: conv(&vs / "conv", c_in, c_out, shape),
            bn: BatchNorm2d::new(&vs / "bn", c_out, frozen),
            shape,
            folded: None,
        }
    }

    /// Folds the batch norm into the conv for inference in `kind`; training still uses the
    /// var store's own conv and BN.
    pub fn fold_batch_norm(&mut self, kind: Kind) {
        self.folded = Some(FoldedConv::new(
            &self.conv,
            &self.bn,
            self.shape.stride,
            self.shape.padding(),
            self.shape.dilation,
            self.shape.groups,
            kind,
        ));
    }

    /// Multiply-adds over an input of `[h, w]`, and the output's size.
    pub fn multiply_adds(&self, [h, w]: [i64; 2]) -> (i64, [i64; 2]) {
        let out = |n: i64| {
            let s = self.shape;
            (n + 2 * s.padding() - s.dilation * (s.kernel - 1) - 1) / s.stride + 1
        };
        let out_hw = [out(h), out(w)];
        let per_pixel: i64 = self.conv.ws.size().iter().product();
        (out_hw[0] * out_hw[1] * per_pixel, out_hw)
    }

    pub fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        match (&self.folded, train) {
            (Some(folded), false) => folded.forward_relu(xs),
            _ => self.bn.forward_t(&xs.apply(&self.conv), train).relu(),
        }
    }
}
