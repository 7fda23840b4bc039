//! The shared CNN, applied to all V camera images as one batch (docs/design.md §7). ResNets use
//! torchvision's names under DETR's `backbone.0.body`, so DETR/torchvision weights load.
use super::config::{BackboneConfig, BackboneKind, FeatureLevel};
use super::conv_bn_relu::{conv, ConvBnRelu, ConvShape, CONV_INIT};
use super::norm::BatchNorm2d;
use super::separable_cnn::{SeparableCnn, SEPARABLE_CHANNELS};
use tch::{nn, Kind, Tensor};

/// torchvision's ImageNet normalization; images enter the model as RGB in [0, 1].
const IMAGENET_MEAN: [f64; 3] = [0.485, 0.456, 0.406];
const IMAGENET_STD: [f64; 3] = [0.229, 0.224, 0.225];

/// A ResNet conv: `kernel`×`kernel`, not dilated, not grouped.
fn plain(kernel: i64, stride: i64) -> ConvShape {
    ConvShape {
        kernel,
        stride,
        dilation: 1,
        groups: 1,
    }
}

#[derive(Debug)]
struct Downsample {
    conv: nn::Conv2D,
    bn: BatchNorm2d,
}

/// torchvision's `BasicBlock` (expansion 1) or `Bottleneck` (expansion 4, stride on conv2).
#[derive(Debug)]
struct ResidualBlock {
    convs: Vec<(nn::Conv2D, BatchNorm2d)>,
    downsample: Option<Downsample>,
}

impl ResidualBlock {
    fn new(
        vs: &nn::Path,
        c_in: i64,
        width: i64,
        stride: i64,
        bottleneck: bool,
        frozen: bool,
    ) -> Self {
        let expansion = if bottleneck { 4 } else { 1 };
        let c_out = width * expansion;
        // (in, out, kernel, stride) of conv1.., torchvision's layout.
        let shapes: Vec<(i64, i64, i64, i64)> = if bottleneck {
            vec![
                (c_in, width, 1, 1),
                (width, width, 3, stride),
                (width, c_out, 1, 1),
            ]
        } else {
            vec![(c_in, width, 3, stride), (width, width, 3, 1)]
        };
        let convs = shapes
            .into_iter()
            .enumerate()
            .map(|(i, (a, b, k, s))| {
                (
                    conv(vs / format!("conv{}", i + 1), a, b, plain(k, s)),
                    BatchNorm2d::new(vs / format!("bn{}", i + 1), b, frozen),
                )
            })
            .collect();
        let downsample = (stride != 1 || c_in != c_out).then(|| Downsample {
            conv: conv(vs / "downsample" / 0, c_in, c_out, plain(1, stride)),
            bn: BatchNorm2d::new(vs / "downsample" / 1, c_out, frozen),
        });
        Self { convs, downsample }
    }

    fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        let last = self.convs.len() - 1;
        let mut y = xs.shallow_clone();
        for (i, (conv, bn)) in self.convs.iter().enumerate() {
            y = bn.forward_t(&y.apply(conv), train);
            if i < last {
                y = y.relu();
            }
        }
        let identity = match &self.downsample {
            Some(d) => d.bn.forward_t(&xs.apply(&d.conv), train),
            None => xs.shallow_clone(),
        };
        (y + identity).relu()
    }
}

#[derive(Debug)]
struct ResNet {
    conv1: nn::Conv2D,
    bn1: BatchNorm2d,
    /// layer1.. up to the last stage the configured output needs.
    layers: Vec<Vec<ResidualBlock>>,
}

impl ResNet {
    fn new(body: &nn::Path, kind: BackboneKind, base: i64, stages: usize, frozen: bool) -> Self {
        let (blocks, bottleneck): ([usize; 4], bool) = match kind {
            BackboneKind::Resnet18 => ([2, 2, 2, 2], false),
            BackboneKind::Resnet34 => ([3, 4, 6, 3], false),
            BackboneKind::Resnet50 => ([3, 4, 6, 3], true),
            BackboneKind::Light | BackboneKind::Separable => {
                unreachable!("the light CNNs are built by LightCnn and SeparableCnn")
            }
        };
        let expansion = if bottleneck { 4 } else { 1 };
        let mut c_in = base;
        let layers = (0..stages)
            .map(|stage| {
                let width = base << stage;
                let vs = body / format!("layer{}", stage + 1);
                (0..blocks[stage])
                    .map(|b| {
                        let stride = if stage > 0 && b == 0 { 2 } else { 1 };
                        let block =
                            ResidualBlock::new(&(&vs / b), c_in, width, stride, bottleneck, frozen);
                        c_in = width * expansion;
                        block
                    })
                    .collect()
            })
            .collect();
        Self {
            conv1: nn::conv2d(
                body / "conv1",
                3,
                base,
                7,
                nn::ConvConfig {
                    stride: 2,
                    padding: 3,
                    bias: false,
                    ws_init: CONV_INIT,
                    ..Default::default()
                },
            ),
            bn1: BatchNorm2d::new(body / "bn1", base, frozen),
            layers,
        }
    }

    /// The outputs of every built stage, layer1 (stride 4) first.
    fn forward_t(&self, xs: &Tensor, train: bool) -> Vec<Tensor> {
        let mut x = self
            .bn1
            .forward_t(&xs.apply(&self.conv1), train)
            .relu()
            .max_pool2d([3, 3], [2, 2], [1, 1], [1, 1], false);
        let mut outputs = Vec::with_capacity(self.layers.len());
        for stage in &self.layers {
            for block in stage {
                x = block.forward_t(&x, train);
            }
            outputs.push(x.shallow_clone());
        }
        outputs
    }
}

/// The light CNN's (channels, stride) per layer: stride 8 after layer 5, 16 after layer 7.
const LIGHT_LAYERS: [(i64, i64); 7] = [
    (32, 2),
    (32, 1),
    (64, 2),
    (64, 1),
    (128, 2),
    (128, 1),
    (128, 2),
];
const LIGHT_STRIDE8_LAYER: usize = 5;

#[derive(Debug)]
struct LightCnn {
    layers: Vec<ConvBnRelu>,
}

impl LightCnn {
    fn new(body: &nn::Path, frozen: bool) -> Self {
        let mut c_in = 3;
        let layers = LIGHT_LAYERS
            .iter()
            .enumerate()
            .map(|(i, &(c_out, stride))| {
                let layer = ConvBnRelu::new(body / "layers" / i, c_in, c_out, stride, 1, frozen);
                c_in = c_out;
                layer
            })
            .collect();
        Self { layers }
    }

    fn fold_batch_norm(&mut self, kind: Kind) {
        for layer in &mut self.layers {
            layer.fold_batch_norm(kind);
        }
    }

    /// Multiply-adds for one image of `[h, w]`, and the sizes of the stride-8 and stride-16
    /// maps.
    fn multiply_adds(&self, hw: [i64; 2]) -> (i64, [i64; 2], [i64; 2]) {
        let (mut total, mut hw) = (0, hw);
        let mut stride8 = hw;
        for (i, layer) in self.layers.iter().enumerate() {
            let (macs, out) = layer.multiply_adds(hw);
            (total, hw) = (total + macs, out);
            if i == LIGHT_STRIDE8_LAYER {
                stride8 = hw;
            }
        }
        (total, stride8, hw)
    }

    /// The stride-8 and stride-16 maps.
    fn forward_t(&self, xs: &Tensor, train: bool) -> (Tensor, Tensor) {
        let mut x = xs.shallow_clone();
        let mut stride8 = None;
        for (i, layer) in self.layers.iter().enumerate() {
            x = layer.forward_t(&x, train);
            if i == LIGHT_STRIDE8_LAYER {
                stride8 = Some(x.shallow_clone());
            }
        }
        (stride8.expect("the light CNN has a stride-8 layer"), x)
    }
}

#[derive(Debug)]
enum Body {
    ResNet(ResNet),
    Light(LightCnn),
    Separable(SeparableCnn),
}

/// `c3`: stride-8 map plus the stride-16 map upsampled, each 1×1-projected (docs/design.md §8).
#[derive(Debug)]
struct Neck {
    stride8: nn::Conv2D,
    stride16: nn::Conv2D,
}

#[derive(Debug)]
pub struct Backbone {
    body: Body,
    neck: Option<Neck>,
    output: FeatureLevel,
    out_channels: i64,
}

impl Backbone {
    /// `vs` is the model root; parameters go under `backbone.0.body` (and `backbone.0.neck`).
    pub fn new(vs: &nn::Path, config: &BackboneConfig) -> Self {
        let root = vs / "backbone" / 0;
        let body_path = &root / "body";
        let frozen = config.frozen_batch_norm;
        let (body, c8, c16, c32) = match config.kind {
            BackboneKind::Light => (Body::Light(LightCnn::new(&body_path, frozen)), 128, 128, 0),
            BackboneKind::Separable => {
                let body = Body::Separable(SeparableCnn::new(&body_path, frozen));
                (body, SEPARABLE_CHANNELS, SEPARABLE_CHANNELS, 0)
            }
            kind => {
                let stages = match config.output {
                    FeatureLevel::C5 => 4,
                    FeatureLevel::C4 | FeatureLevel::C3 => 3,
                };
                let expansion = if kind == BackboneKind::Resnet50 { 4 } else { 1 };
                let base = config.resnet_width;
                (
                    Body::ResNet(ResNet::new(&body_path, kind, base, stages, frozen)),
                    2 * base * expansion,
                    4 * base * expansion,
                    8 * base * expansion,
                )
            }
        };
        let projection = |name: &str, c_in| {
            nn::conv2d(
                &root / "neck" / name,
                c_in,
                config.neck_channels,
                1,
                Default::default(),
            )
        };
        let (neck, out_channels) = match config.output {
            FeatureLevel::C5 => (None, c32),
            FeatureLevel::C4 => (None, c16),
            FeatureLevel::C3 => (
                Some(Neck {
                    stride8: projection("stride8", c8),
                    stride16: projection("stride16", c16),
                }),
                config.neck_channels,
            ),
        };
        Self {
            body,
            neck,
            output: config.output,
            out_channels,
        }
    }

    pub fn out_channels(&self) -> i64 {
        self.out_channels
    }

    pub fn stride(&self) -> i64 {
        stride_of(self.output)
    }

    /// Folds the light CNNs' batch norms into their convs for inference in `kind` (ResNets
    /// keep theirs: only the light CNNs are served).
    pub fn fold_batch_norm(&mut self, kind: Kind) {
        match &mut self.body {
            Body::Light(cnn) => cnn.fold_batch_norm(kind),
            Body::Separable(cnn) => cnn.fold_batch_norm(kind),
            Body::ResNet(_) => {}
        }
    }

    /// Multiply-adds of one camera's image of `[h, w]` through the light CNNs and their neck
    /// (`None` for a ResNet, which only tests and the thesis's baseline run).
    pub fn multiply_adds(&self, hw: [i64; 2]) -> Option<i64> {
        let (body, stride8, stride16) = match &self.body {
            Body::Light(cnn) => cnn.multiply_adds(hw),
            Body::Separable(cnn) => cnn.multiply_adds(hw),
            Body::ResNet(_) => return None,
        };
        let neck = self.neck.as_ref()?;
        let projection = |conv: &nn::Conv2D, [h, w]: [i64; 2]| -> i64 {
            h * w * conv.ws.size().iter().product::<i64>()
        };
        Some(body + projection(&neck.stride8, stride8) + projection(&neck.stride16, stride16))
    }

    /// images [V, 3, H, W], RGB in [0, 1] → features [V, C, h, w] in `kind`: the images are
    /// normalized in their own kind, then every convolution runs in `kind`.
    pub fn forward_t(&self, images: &Tensor, train: bool, kind: Kind) -> Tensor {
        let mean = Tensor::from_slice(&IMAGENET_MEAN)
            .to_kind(images.kind())
            .to_device(images.device())
            .view([1, 3, 1, 1]);
        let std = Tensor::from_slice(&IMAGENET_STD)
            .to_kind(images.kind())
            .to_device(images.device())
            .view([1, 3, 1, 1]);
        let xs = ((images - mean) / std).to_kind(kind);
        let (stride8, stride16, stride32) = match &self.body {
            Body::Light(cnn) => {
                let (s8, s16) = cnn.forward_t(&xs, train);
                (Some(s8), s16, None)
            }
            Body::Separable(cnn) => {
                let (s8, s16) = cnn.forward_t(&xs, train);
                (Some(s8), s16, None)
            }
            Body::ResNet(resnet) => {
                let mut stages = resnet.forward_t(&xs, train);
                let stride32 = (stages.len() == 4).then(|| stages.pop().expect("four stages"));
                let stride16 = stages.pop().expect("at least three stages");
                (stages.pop(), stride16, stride32)
            }
        };
        match (self.output, &self.neck) {
            (FeatureLevel::C5, _) => stride32.expect("c5 builds layer4"),
            (FeatureLevel::C4, _) => stride16,
            (FeatureLevel::C3, Some(neck)) => {
                let s8 = stride8.expect("c3 has a stride-8 map").apply(&neck.stride8);
                let size = s8.size();
                let up = stride16.apply(&neck.stride16).upsample_bilinear2d(
                    [size[2], size[3]],
                    false,
                    None,
                    None,
                );
                s8 + up
            }
            (FeatureLevel::C3, None) => unreachable!("c3 always builds its neck"),
        }
    }
}

pub fn stride_of(level: FeatureLevel) -> i64 {
    match level {
        FeatureLevel::C5 => 32,
        FeatureLevel::C4 => 16,
        FeatureLevel::C3 => 8,
    }
}

/// The feature-map size [h, w] for an image: every stride-2 layer maps n to ⌈n/2⌉.
pub fn feature_size(image_height: i64, image_width: i64, stride: i64) -> [i64; 2] {
    let halvings = stride.trailing_zeros();
    let shrink = |mut n: i64| {
        for _ in 0..halvings {
            n = (n + 1) / 2;
        }
        n
    };
    [shrink(image_height), shrink(image_width)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feature_size_matches_the_convolutions() {
        // 270 → 135 → 68 → 34 at stride 8; 480 → 60.
        assert_eq!(feature_size(270, 480, 8), [34, 60]);
        let config = BackboneConfig {
            kind: BackboneKind::Light,
            output: FeatureLevel::C3,
            frozen_batch_norm: false,
            neck_channels: 8,
            resnet_width: 64,
        };
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let backbone = Backbone::new(&vs.root(), &config);
        let images = Tensor::rand([2, 3, 45, 70], (tch::Kind::Float, tch::Device::Cpu));
        let features = tch::no_grad(|| backbone.forward_t(&images, false, Kind::Float));
        let [h, w] = feature_size(45, 70, backbone.stride());
        assert_eq!(features.size(), [2, 8, h, w]);
    }
}
