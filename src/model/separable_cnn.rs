//! The separable CNN (docs/design.md §8): the light CNN's student, about a seventh of its
//! multiply-adds at the same input and the same stride-8/16 outputs. Two plain 3×3 convs take
//! the image to stride 4, so nothing wide runs at half resolution; then MobileNetV1's
//! depthwise-separable blocks (a depthwise 3×3, then a pointwise 1×1), each conv-BN-ReLU.
//! Group and depthwise convs run near their FLOP ratio on AVX2; MobileNetV2's wide expansions
//! are memory-bound there (docs/experiments.md, the scouting table).
use super::conv_bn_relu::{ConvBnRelu, ConvShape};
use tch::{nn, Kind, Tensor};

/// The stem's (channels, stride): to stride 4.
const STEM: [(i64, i64); 2] = [(16, 2), (32, 2)];
/// The blocks' (channels, stride): stride 8 after block 4, 16 after block 5.
const BLOCKS: [(i64, i64); 5] = [(64, 1), (128, 2), (128, 1), (128, 1), (128, 2)];
const STRIDE8_BLOCK: usize = 3;
/// Channels of the stride-8 and stride-16 maps, as the light CNN's: a student's neck has the
/// teacher's shapes, so it starts from the teacher's.
pub const SEPARABLE_CHANNELS: i64 = 128;

/// A depthwise 3×3 and a pointwise 1×1, as `depthwise` / `pointwise`.
#[derive(Debug)]
struct SeparableBlock {
    depthwise: ConvBnRelu,
    pointwise: ConvBnRelu,
}

impl SeparableBlock {
    fn new(vs: nn::Path, c_in: i64, c_out: i64, stride: i64, frozen: bool) -> Self {
        Self {
            depthwise: ConvBnRelu::with_shape(
                &vs / "depthwise",
                c_in,
                c_in,
                ConvShape::depthwise(c_in, stride),
                frozen,
            ),
            pointwise: ConvBnRelu::with_shape(
                &vs / "pointwise",
                c_in,
                c_out,
                ConvShape::pointwise(),
                frozen,
            ),
        }
    }

    fn fold_batch_norm(&mut self, kind: Kind) {
        self.depthwise.fold_batch_norm(kind);
        self.pointwise.fold_batch_norm(kind);
    }

    fn multiply_adds(&self, hw: [i64; 2]) -> (i64, [i64; 2]) {
        let (depthwise, hw) = self.depthwise.multiply_adds(hw);
        let (pointwise, hw) = self.pointwise.multiply_adds(hw);
        (depthwise + pointwise, hw)
    }

    fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        self.pointwise
            .forward_t(&self.depthwise.forward_t(xs, train), train)
    }
}

#[derive(Debug)]
pub struct SeparableCnn {
    stem: Vec<ConvBnRelu>,
    blocks: Vec<SeparableBlock>,
}

impl SeparableCnn {
    /// `body` is `backbone.0.body`.
    pub fn new(body: &nn::Path, frozen: bool) -> Self {
        let mut c_in = 3;
        let stem = STEM
            .iter()
            .enumerate()
            .map(|(i, &(c_out, stride))| {
                let layer = ConvBnRelu::new(body / "stem" / i, c_in, c_out, stride, 1, frozen);
                c_in = c_out;
                layer
            })
            .collect();
        let blocks = BLOCKS
            .iter()
            .enumerate()
            .map(|(i, &(c_out, stride))| {
                let block = SeparableBlock::new(body / "blocks" / i, c_in, c_out, stride, frozen);
                c_in = c_out;
                block
            })
            .collect();
        Self { stem, blocks }
    }

    pub fn fold_batch_norm(&mut self, kind: Kind) {
        for layer in &mut self.stem {
            layer.fold_batch_norm(kind);
        }
        for block in &mut self.blocks {
            block.fold_batch_norm(kind);
        }
    }

    /// Multiply-adds for one image of `[h, w]`, and the sizes of the stride-8 and stride-16
    /// maps.
    pub fn multiply_adds(&self, hw: [i64; 2]) -> (i64, [i64; 2], [i64; 2]) {
        let (mut total, mut hw) = (0, hw);
        let mut stride8 = hw;
        for layer in &self.stem {
            let (macs, out) = layer.multiply_adds(hw);
            (total, hw) = (total + macs, out);
        }
        for (i, block) in self.blocks.iter().enumerate() {
            let (macs, out) = block.multiply_adds(hw);
            (total, hw) = (total + macs, out);
            if i == STRIDE8_BLOCK {
                stride8 = hw;
            }
        }
        (total, stride8, hw)
    }

    /// The stride-8 and stride-16 maps, `SEPARABLE_CHANNELS` each.
    pub fn forward_t(&self, xs: &Tensor, train: bool) -> (Tensor, Tensor) {
        let mut x = self
            .stem
            .iter()
            .fold(xs.shallow_clone(), |x, layer| layer.forward_t(&x, train));
        let mut stride8 = None;
        for (i, block) in self.blocks.iter().enumerate() {
            x = block.forward_t(&x, train);
            if i == STRIDE8_BLOCK {
                stride8 = Some(x.shallow_clone());
            }
        }
        (stride8.expect("the separable CNN has a stride-8 block"), x)
    }
}
