//! An encoded camera image straight to the model's input size. A JPEG is decoded by
//! libjpeg-turbo (mozjpeg) at the smallest DCT scale n/8 that still covers that size: a
//! full-HD frame for a 480×270 input decodes at 1/4, so the inverse DCT, the colour conversion
//! and the resize never run at full size. Then the usual resize takes it to the exact size.
use super::images::resize_for_model;
use anyhow::{Context, Result};
use image::{ImageFormat, RgbImage};
use mozjpeg::Decompress;
use std::path::Path;

/// `bytes` in `format` (JPEG or PNG) as an image of exactly `width` × `height`.
pub fn decode_for_model(
    bytes: &[u8],
    format: ImageFormat,
    width: u32,
    height: u32,
) -> Result<RgbImage> {
    fit(
        decode_at_least(bytes, format, width, height)?,
        width,
        height,
    )
}

/// An image file for a `width` × `height` input, decoded as the service decodes a posted
/// image, so that `mcmot track` equals the service.
pub fn read_image_for_model(path: &Path, width: u32, height: u32) -> Result<RgbImage> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let format = image::guess_format(&bytes)
        .with_context(|| format!("{}: not an image format mcmot reads", path.display()))?;
    decode_for_model(&bytes, format, width, height)
        .with_context(|| format!("cannot decode {}", path.display()))
}

/// `bytes` in `format`, decoded no larger than it needs to be for a `width` × `height` input:
/// a JPEG at its DCT scale, anything else whole.
pub fn decode_at_least(
    bytes: &[u8],
    format: ImageFormat,
    width: u32,
    height: u32,
) -> Result<RgbImage> {
    if format == ImageFormat::Jpeg {
        if let Some(image) = decode_jpeg_at_least(bytes, width, height) {
            return Ok(image);
        }
    }
    Ok(image::load_from_memory_with_format(bytes, format)?.into_rgb8())
}

/// `image` at exactly `width` × `height`.
pub fn fit(image: RgbImage, width: u32, height: u32) -> Result<RgbImage> {
    if image.dimensions() == (width, height) {
        return Ok(image);
    }
    resize_for_model(&image, width, height)
}

/// A JPEG at the smallest DCT scale n/8 (libjpeg-turbo's `scale_num`, n < 8) that still
/// covers `width` × `height`; `None` when only full size does, which the `image` crate's
/// decoder does as fast, or when libjpeg cannot decode it (the `image` crate then says why).
pub fn decode_jpeg_at_least(bytes: &[u8], width: u32, height: u32) -> Option<RgbImage> {
    // libjpeg reports errors by unwinding through its C frames (mozjpeg's `unwinding`).
    std::panic::catch_unwind(|| {
        let mut decoder = Decompress::new_mem(bytes).ok()?;
        let (w, h) = decoder.size();
        let covers = |n: usize| w * n >= 8 * width as usize && h * n >= 8 * height as usize;
        let numerator = (1..8).find(|&n| covers(n))?;
        decoder.scale(numerator as u8);
        let mut started = decoder.rgb().ok()?;
        let (w, h) = (started.width() as u32, started.height() as u32);
        let pixels = started.read_scanlines::<u8>().ok()?;
        started.finish().ok()?;
        RgbImage::from_raw(w, h, pixels)
    })
    .ok()
    .flatten()
}
