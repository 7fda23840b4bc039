//! Image augmentation in training, per camera and per sample: what two real cameras differ
//! in (white balance, exposure, gamma, saturation, sensor noise, focus, compression) and a
//! camera that drops out. Photometric, so the targets stay exactly right; the geometric knobs
//! (a calibration a few pixels off, cameras left out) are drawn by `sample_view.rs`. Every
//! draw comes from the sample's own seeded RNG, so a resumed run repeats an uninterrupted one.
use anyhow::{bail, Result};
use image::codecs::jpeg::JpegEncoder;
use image::RgbImage;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor};

/// Every knob; the defaults change nothing, so a recipe opts in with `[augment]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AugmentConfig {
    /// Per camera, an independent gain per RGB channel, uniform in [lo, hi] (white balance).
    pub channel_gain: [f64; 2],
    /// Per camera, one gain for all channels (exposure).
    pub brightness: [f64; 2],
    /// Per camera, v ↦ v^γ.
    pub gamma: [f64; 2],
    /// Per camera, the colour's distance from its grey scaled by this (0: grey).
    pub saturation: [f64; 2],
    /// Per camera, a hue rotation (about the grey axis) uniform in ±`hue_degrees`.
    pub hue_degrees: f64,
    /// Per camera, Gaussian noise with σ uniform in [0, noise_sigma] (0–255 units).
    pub noise_sigma: f64,
    /// Per camera, the chance of a Gaussian blur with σ uniform in [0.3, blur_sigma] pixels.
    pub blur_probability: f64,
    pub blur_sigma: f64,
    /// Per camera, the chance of a JPEG round trip at a quality uniform in `jpeg_quality`.
    pub jpeg_probability: f64,
    pub jpeg_quality: [u8; 2],
    /// Per camera, the chance its image is black for the sample (a dead or missing camera).
    pub camera_dropout: f64,
    /// Per sample and camera, the calibration the model is given is off by a mean shift,
    /// uniform in [lo, hi] pixels of the dataset's images, of the area's points from where the
    /// image shows them (a small rotation and move of the pose).
    pub calibration_noise_px: [f64; 2],
    /// Per sample, the chance that some cameras are left out of it altogether (absent, not
    /// black): the model sees rigs of fewer cameras.
    pub leave_out_probability: f64,
    /// How many cameras a sample leaves out at most (uniform in 1..=this; one always stays).
    pub max_left_out: usize,
}

impl Default for AugmentConfig {
    fn default() -> Self {
        Self {
            channel_gain: [1.0, 1.0],
            brightness: [1.0, 1.0],
            gamma: [1.0, 1.0],
            saturation: [1.0, 1.0],
            hue_degrees: 0.0,
            noise_sigma: 0.0,
            blur_probability: 0.0,
            blur_sigma: 1.5,
            jpeg_probability: 0.0,
            jpeg_quality: [60, 95],
            camera_dropout: 0.0,
            calibration_noise_px: [0.0, 0.0],
            leave_out_probability: 0.0,
            max_left_out: 1,
        }
    }
}

/// What one camera gets in one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraAugment {
    pub gains: [f64; 3],
    pub gamma: f64,
    pub saturation: f64,
    pub hue_degrees: f64,
    pub noise_sigma: f64,
    pub blur_sigma: Option<f64>,
    pub jpeg_quality: Option<u8>,
    pub dropped: bool,
}

impl AugmentConfig {
    /// Whether any image knob differs from "change nothing".
    pub fn is_active(&self) -> bool {
        let geometric_only = AugmentConfig {
            calibration_noise_px: self.calibration_noise_px,
            leave_out_probability: self.leave_out_probability,
            max_left_out: self.max_left_out,
            ..AugmentConfig::default()
        };
        *self != geometric_only
    }

    /// Whether a sample's cameras or their calibrations are drawn (`sample_view.rs`).
    pub fn is_geometric(&self) -> bool {
        self.calibration_noise_px != [0.0, 0.0] || self.leave_out_probability > 0.0
    }

    pub fn validate(&self) -> Result<()> {
        let range = |field: &str, [lo, hi]: [f64; 2], min: f64, max: f64| -> Result<()> {
            if !(lo.is_finite() && hi.is_finite() && min <= lo && lo <= hi && hi <= max) {
                bail!(
                    "augment field `{field}`: needs {min} <= lo <= hi <= {max}, got [{lo}, {hi}]"
                );
            }
            Ok(())
        };
        range("channel_gain", self.channel_gain, 0.1, 4.0)?;
        range("brightness", self.brightness, 0.1, 4.0)?;
        range("gamma", self.gamma, 0.2, 5.0)?;
        range("saturation", self.saturation, 0.0, 3.0)?;
        let at_most = |field: &str, value: f64, max: f64| -> Result<()> {
            if !(value.is_finite() && (0.0..=max).contains(&value)) {
                bail!("augment field `{field}`: needs 0 <= value <= {max}, got {value}");
            }
            Ok(())
        };
        at_most("noise_sigma", self.noise_sigma, 64.0)?;
        at_most("hue_degrees", self.hue_degrees, 180.0)?;
        at_most("blur_probability", self.blur_probability, 1.0)?;
        at_most("jpeg_probability", self.jpeg_probability, 1.0)?;
        at_most("camera_dropout", self.camera_dropout, 1.0)?;
        range("calibration_noise_px", self.calibration_noise_px, 0.0, 50.0)?;
        at_most("leave_out_probability", self.leave_out_probability, 1.0)?;
        if !(1..=16).contains(&self.max_left_out) {
            bail!(
                "augment field `max_left_out`: needs 1 <= value <= 16, got {}",
                self.max_left_out
            );
        }
        if !(self.blur_sigma.is_finite() && (0.3..=8.0).contains(&self.blur_sigma)) {
            bail!(
                "augment field `blur_sigma`: needs 0.3 <= sigma <= 8, got {}",
                self.blur_sigma
            );
        }
        let [lo, hi] = self.jpeg_quality;
        if !(1 <= lo && lo <= hi && hi <= 100) {
            bail!("augment field `jpeg_quality`: needs 1 <= lo <= hi <= 100, got [{lo}, {hi}]");
        }
        Ok(())
    }

    /// One draw per camera (the draws happen in a fixed order; the hue, added last, only when
    /// enabled, so recipes without it draw what they drew before it existed).
    pub fn draw(&self, cameras: usize, rng: &mut ChaCha8Rng) -> Vec<CameraAugment> {
        let uniform = |rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]| {
            if lo == hi {
                lo
            } else {
                rng.random_range(lo..=hi)
            }
        };
        (0..cameras)
            .map(|_| {
                let brightness = uniform(rng, self.brightness);
                let gains = [0; 3].map(|_| brightness * uniform(rng, self.channel_gain));
                let gamma = uniform(rng, self.gamma);
                let saturation = uniform(rng, self.saturation);
                let noise_sigma = uniform(rng, [0.0, self.noise_sigma]);
                let blurred = rng.random::<f64>() < self.blur_probability;
                let blur_sigma = uniform(rng, [0.3, self.blur_sigma]);
                let compressed = rng.random::<f64>() < self.jpeg_probability;
                let [qlo, qhi] = self.jpeg_quality;
                let quality = rng.random_range(qlo..=qhi);
                let dropped = rng.random::<f64>() < self.camera_dropout;
                let hue_degrees = if self.hue_degrees > 0.0 {
                    uniform(rng, [-self.hue_degrees, self.hue_degrees])
                } else {
                    0.0
                };
                CameraAugment {
                    gains,
                    gamma,
                    saturation,
                    hue_degrees,
                    noise_sigma,
                    blur_sigma: blurred.then_some(blur_sigma),
                    jpeg_quality: compressed.then_some(quality),
                    dropped,
                }
            })
            .collect()
    }

    /// images [V, 3, H, W] RGB in [0, 1] → the same shape, each camera augmented.
    pub fn apply(&self, images: &Tensor, rng: &mut ChaCha8Rng) -> Result<Tensor> {
        if !self.is_active() {
            return Ok(images.shallow_clone());
        }
        let v = images.size()[0] as usize;
        let draws = self.draw(v, rng);
        let cameras = (0..v)
            .map(|i| apply_camera(&images.get(i as i64), &draws[i], rng))
            .collect::<Result<Vec<_>>>()?;
        Ok(Tensor::stack(&cameras, 0))
    }
}

/// One camera's image [3, H, W] in [0, 1] under one draw.
pub fn apply_camera(image: &Tensor, draw: &CameraAugment, rng: &mut ChaCha8Rng) -> Result<Tensor> {
    if draw.dropped {
        return Ok(image.zeros_like());
    }
    let gains = Tensor::from_slice(&draw.gains.map(|g| g as f32)).view([3, 1, 1]);
    let mut x = (image.to_kind(Kind::Float) * gains).clamp(0.0, 1.0);
    if draw.gamma != 1.0 {
        x = x.pow_tensor_scalar(draw.gamma);
    }
    if draw.saturation != 1.0 {
        let grey = x.mean_dim(0, true, Kind::Float);
        x = (&grey + (&x - &grey) * draw.saturation).clamp(0.0, 1.0);
    }
    if draw.hue_degrees != 0.0 {
        x = rotate_hue(&x, draw.hue_degrees);
    }
    if let Some(sigma) = draw.blur_sigma {
        x = gaussian_blur(&x, sigma);
    }
    if draw.noise_sigma > 0.0 {
        let normal = Normal::new(0.0f32, (draw.noise_sigma / 255.0) as f32)?;
        let noise: Vec<f32> = (0..x.numel()).map(|_| normal.sample(rng)).collect();
        x = (x + Tensor::from_slice(&noise).view_as(image)).clamp(0.0, 1.0);
    }
    if let Some(quality) = draw.jpeg_quality {
        x = jpeg_round_trip(&x, quality)?;
    }
    Ok(x)
}

/// Rotates every pixel's RGB vector about the grey axis (1, 1, 1) by `degrees` (Rodrigues):
/// greys stay, hues turn, and the mean of the channels is kept.
fn rotate_hue(image: &Tensor, degrees: f64) -> Tensor {
    let (sin, cos) = degrees.to_radians().sin_cos();
    let u = 1.0 / 3f64.sqrt();
    let k = [[0.0, -u, u], [u, 0.0, -u], [-u, u, 0.0]];
    let mut m = [0f32; 9];
    for r in 0..3 {
        for c in 0..3 {
            let identity = if r == c { 1.0 } else { 0.0 };
            m[3 * r + c] = (cos * identity + (1.0 - cos) * u * u + sin * k[r][c]) as f32;
        }
    }
    let size = image.size();
    let rotation = Tensor::from_slice(&m).view([3, 3]);
    rotation
        .matmul(&image.reshape([3, -1]))
        .view(size.as_slice())
        .clamp(0.0, 1.0)
}

/// A separable Gaussian blur of [3, H, W], edges replicated.
fn gaussian_blur(image: &Tensor, sigma: f64) -> Tensor {
    let radius = (3.0 * sigma).ceil() as i64;
    let weights: Vec<f32> = (-radius..=radius)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let sum: f32 = weights.iter().sum();
    let kernel = Tensor::from_slice(&weights) / sum as f64;
    let n = 2 * radius + 1;
    let x = image
        .unsqueeze(0)
        .replication_pad2d([radius, radius, radius, radius]);
    let horizontal = kernel.view([1, 1, 1, n]).repeat([3, 1, 1, 1]);
    let vertical = kernel.view([1, 1, n, 1]).repeat([3, 1, 1, 1]);
    x.conv2d(&horizontal, None::<Tensor>, [1, 1], [0, 0], [1, 1], 3)
        .conv2d(&vertical, None::<Tensor>, [1, 1], [0, 0], [1, 1], 3)
        .squeeze_dim(0)
}

/// Encodes [3, H, W] as a JPEG at `quality` and decodes it back.
fn jpeg_round_trip(image: &Tensor, quality: u8) -> Result<Tensor> {
    let size = image.size();
    let (h, w) = (size[1], size[2]);
    let bytes: Vec<u8> = Vec::try_from(
        (image * 255.0)
            .round()
            .clamp(0.0, 255.0)
            .to_kind(Kind::Uint8)
            .permute([1, 2, 0])
            .contiguous()
            .flatten(0, -1),
    )?;
    let rgb =
        RgbImage::from_raw(w as u32, h as u32, bytes).expect("a [3, H, W] tensor has H·W·3 bytes");
    let mut encoded = Vec::new();
    JpegEncoder::new_with_quality(&mut encoded, quality).encode_image(&rgb)?;
    let decoded = image::load_from_memory(&encoded)?.to_rgb8();
    Ok(Tensor::from_slice(decoded.as_raw())
        .view([h, w, 3])
        .permute([2, 0, 1])
        .to_kind(Kind::Float)
        / 255.0)
}
