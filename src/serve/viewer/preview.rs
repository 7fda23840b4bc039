//! Camera frames for viewers: each image downscaled to at most `PREVIEW_SIDE` pixels on its
//! longer side and re-encoded as a small JPEG, so that a viewer's stream costs tens of
//! kilobytes a camera and timestep, whatever the cameras send.
use crate::preprocess::resize_for_model;
use crate::serve::wire::CameraFrame;
use anyhow::{Context, Result};
use base64::Engine;
use image::codecs::jpeg::JpegEncoder;
use image::RgbImage;

pub const PREVIEW_SIDE: u32 = 480;
/// Enough to tell people apart at this size; a third of the bytes of quality 90.
const PREVIEW_QUALITY: u8 = 70;

/// `image` (camera `camera`'s, as decoded) as a viewer's frame.
pub fn camera_frame(camera: &str, image: &RgbImage) -> Result<CameraFrame> {
    let (width, height) = preview_size(image.width(), image.height());
    let resized;
    let small = if (width, height) == image.dimensions() {
        image
    } else {
        resized = resize_for_model(image, width, height)?;
        &resized
    };
    let mut jpeg = Vec::new();
    JpegEncoder::new_with_quality(&mut jpeg, PREVIEW_QUALITY)
        .encode_image(small)
        .with_context(|| format!("camera `{camera}`: cannot encode its viewer frame"))?;
    Ok(CameraFrame {
        camera: camera.to_owned(),
        width,
        height,
        jpeg_base64: base64::engine::general_purpose::STANDARD.encode(&jpeg),
    })
}

/// The image's size scaled down (never up) to fit `PREVIEW_SIDE`, aspect kept.
fn preview_size(width: u32, height: u32) -> (u32, u32) {
    let longer = width.max(height);
    if longer <= PREVIEW_SIDE {
        return (width, height);
    }
    let scale = |side: u32| ((side as u64 * PREVIEW_SIDE as u64) / longer as u64).max(1) as u32;
    (scale(width), scale(height))
}

#[cfg(test)]
mod tests {
    use super::*;
    use base64::Engine;

    #[test]
    fn frames_are_downscaled_jpegs_with_the_aspect_kept() {
        assert_eq!(preview_size(1920, 1080), (480, 270));
        assert_eq!(preview_size(1080, 1920), (270, 480));
        assert_eq!(preview_size(96, 64), (96, 64));
        assert_eq!(preview_size(4000, 3), (480, 1));
        let image = RgbImage::from_fn(1920, 1080, |x, y| {
            image::Rgb([(x % 256) as u8, (y % 256) as u8, 90])
        });
        let frame = camera_frame("C1", &image).unwrap();
        assert_eq!(
            (frame.camera.as_str(), frame.width, frame.height),
            ("C1", 480, 270)
        );
        let jpeg = base64::engine::general_purpose::STANDARD
            .decode(&frame.jpeg_base64)
            .unwrap();
        let decoded = image::load_from_memory_with_format(&jpeg, image::ImageFormat::Jpeg).unwrap();
        assert_eq!((decoded.width(), decoded.height()), (480, 270));
    }
}
