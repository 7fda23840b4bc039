//! What happens to one camera image: optics blur it, the camera's white balance and exposure
//! scale its channels, its tone curve bends them, the sensor adds noise, and the encoder
//! compresses it — applied in that order, with one rounding to 8 bits after the noise.
use anyhow::{Context, Result};
use image::codecs::jpeg::JpegEncoder;
use image::RgbImage;
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// The photometric perturbation of one camera; the identity when every field is off.
#[derive(Debug, Clone, PartialEq)]
pub struct Photometric {
    /// Gaussian blur, standard deviation in pixels.
    pub blur: Option<f32>,
    /// Multiplies the R, G and B values (the channel gains times the brightness).
    pub gains: [f32; 3],
    /// Tone curve on values in [0, 1]: v ↦ v^gamma.
    pub gamma: Option<f32>,
    /// Gaussian sensor noise, standard deviation in 0–255 units, per pixel and channel.
    pub noise: Option<f32>,
    /// Re-encode through JPEG at this quality (1–100) and decode back.
    pub jpeg: Option<u8>,
    /// A dead camera: every pixel black, whatever else is set.
    pub black: bool,
}

impl Default for Photometric {
    fn default() -> Self {
        Self {
            blur: None,
            gains: [1.0; 3],
            gamma: None,
            noise: None,
            jpeg: None,
            black: false,
        }
    }
}

impl Photometric {
    /// Whether the image comes out as it went in.
    pub fn is_identity(&self) -> bool {
        *self == Self::default()
    }

    /// The perturbed image; `noise_rng` draws the sensor noise (one stream per frame).
    pub fn apply(&self, image: &RgbImage, noise_rng: &mut impl Rng) -> Result<RgbImage> {
        if self.black {
            return Ok(RgbImage::new(image.width(), image.height()));
        }
        let mut out = match self.blur {
            Some(sigma) if sigma > 0.0 => imageproc::filter::gaussian_blur_f32(image, sigma),
            _ => image.clone(),
        };
        let tone = self.gains != [1.0; 3] || self.gamma.is_some_and(|g| g != 1.0);
        let noise = match self.noise {
            Some(sigma) if sigma > 0.0 => {
                Some(Normal::new(0.0f32, sigma).context("field `--noise`: not a valid sigma")?)
            }
            _ => None,
        };
        if tone || noise.is_some() {
            let curve = self.tone_curves();
            for pixel in out.pixels_mut() {
                for (c, value) in pixel.0.iter_mut().enumerate() {
                    let mut v = curve[c][*value as usize];
                    if let Some(noise) = &noise {
                        v += noise.sample(noise_rng);
                    }
                    *value = v.round().clamp(0.0, 255.0) as u8;
                }
            }
        }
        if let Some(quality) = self.jpeg {
            out = jpeg_round_trip(&out, quality)?;
        }
        Ok(out)
    }

    /// For each channel and 8-bit input, the value after gain and gamma, in 0–255 (unrounded).
    fn tone_curves(&self) -> [[f32; 256]; 3] {
        let gamma = self.gamma.unwrap_or(1.0);
        let mut curves = [[0.0f32; 256]; 3];
        for (curve, gain) in curves.iter_mut().zip(self.gains) {
            for (v, out) in curve.iter_mut().enumerate() {
                let scaled = (v as f32 / 255.0 * gain).clamp(0.0, 1.0);
                *out = 255.0 * scaled.powf(gamma);
            }
        }
        curves
    }
}

/// The image as a JPEG decoder gives it back after encoding at `quality`.
pub fn jpeg_round_trip(image: &RgbImage, quality: u8) -> Result<RgbImage> {
    let mut bytes = Vec::new();
    JpegEncoder::new_with_quality(&mut bytes, quality)
        .encode_image(image)
        .context("cannot encode JPEG")?;
    let decoded = image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)
        .context("cannot decode the JPEG just encoded")?;
    Ok(decoded.to_rgb8())
}
