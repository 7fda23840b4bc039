//! Camera images → the model's input tensor [V, 3, H, W], RGB in [0, 1] at the model's size.
use anyhow::{bail, Result};
use image::{imageops::FilterType, RgbImage};
use tch::{Kind, Tensor};

/// Resizes where needed (the calibration is scaled the same way, DESIGN.md §4) and stacks.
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
            resized = image::imageops::resize(img, width, height, FilterType::Triangle);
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
