//! Camera images → the model's input tensor [V, 3, H, W], RGB in [0, 1] at the model's size.
use anyhow::{bail, Context, Result};
use fast_image_resize::{FilterType, ResizeAlg, ResizeOptions, Resizer};
use image::RgbImage;
use tch::{Kind, Tensor};

/// An image resized to the model's input: bilinear (a triangle filter widened to the scale
/// factor, so downscaling averages rather than aliases).
pub fn resize_for_model(image: &RgbImage, width: u32, height: u32) -> Result<RgbImage> {
    let mut resized = RgbImage::new(width, height);
    let options = ResizeOptions::new().resize_alg(ResizeAlg::Convolution(FilterType::Bilinear));
    Resizer::new()
        .resize(image, &mut resized, &options)
        .with_context(|| {
            format!(
                "cannot resize a {}x{} image to {width}x{height}",
                image.width(),
                image.height()
            )
        })?;
    Ok(resized)
}

/// Resizes where needed (the calibration is scaled the same way, docs/design.md §4) and stacks.
pub fn to_model_input(images: &[RgbImage], width: u32, height: u32) -> Result<Tensor> {
    Ok(to_model_bytes(images, width, height)?.to_kind(Kind::Float) / 255.0)
}

/// The same as bytes [V, 3, H, W] (uint8): a quarter of the memory, for caches.
pub fn to_model_bytes(images: &[RgbImage], width: u32, height: u32) -> Result<Tensor> {
    if images.is_empty() {
        bail!("images: at least one camera image is needed");
    }
    let mut data = Vec::with_capacity(images.len() * 3 * (width * height) as usize);
    for img in images {
        let resized;
        let img = if img.dimensions() == (width, height) {
            img
        } else {
            resized = resize_for_model(img, width, height)?;
            &resized
        };
        // HWC bytes → CHW planes.
        for channel in 0..3 {
            data.extend(img.pixels().map(|p| p.0[channel]));
        }
    }
    let v = images.len() as i64;
    Ok(Tensor::from_slice(&data).view([v, 3, height as i64, width as i64]))
}
