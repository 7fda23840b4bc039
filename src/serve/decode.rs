//! One timestep's image parts → the model's input tensor, on a blocking thread (never on the
//! async runtime). Only JPEG and PNG are accepted; sizes are checked against the calibration
//! from the header, before any pixel is decoded.
use super::config::ImageSizePolicy;
use super::error::ApiError;
use crate::geometry::Camera;
use crate::track::frames::{resize_for_model, to_model_input};
use axum::body::Bytes;
use axum::http::StatusCode;
use image::{ImageFormat, ImageReader, RgbImage};
use std::io::Cursor;
use tch::Tensor;

/// `images[i]` is camera `cameras[i]`'s encoded image. Cameras are decoded and resized in
/// parallel, one thread each: the model waits for the slowest camera, not for their sum.
pub fn decode_timestep(
    cameras: &[Camera],
    images: &[Bytes],
    policy: ImageSizePolicy,
    model_size: [u32; 2],
) -> Result<Tensor, ApiError> {
    let decoded = std::thread::scope(|scope| {
        let decoders: Vec<_> = cameras
            .iter()
            .zip(images)
            .map(|(camera, bytes)| {
                scope.spawn(move || decode_image(camera, bytes, policy, model_size))
            })
            .collect();
        decoders
            .into_iter()
            .map(|decoder| decoder.join().expect("an image decoder thread panicked"))
            .collect::<Result<Vec<RgbImage>, ApiError>>()
    })?;
    let [width, height] = model_size;
    to_model_input(&decoded, width, height).map_err(|e| ApiError::internal(format!("{e:#}")))
}

/// One camera's image, decoded and at the model's size.
fn decode_image(
    camera: &Camera,
    bytes: &[u8],
    policy: ImageSizePolicy,
    model_size: [u32; 2],
) -> Result<RgbImage, ApiError> {
    let field = camera.name.as_str();
    let format = match image::guess_format(bytes) {
        Ok(format @ (ImageFormat::Jpeg | ImageFormat::Png)) => format,
        Ok(other) => {
            return Err(ApiError::new(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                "unsupported_image_format",
                format!("camera `{field}`: {other:?} images are not accepted, only JPEG and PNG"),
            )
            .with_field(field))
        }
        Err(_) => {
            return Err(ApiError::invalid(
                "invalid_image",
                field,
                format!(
                    "camera `{field}`: {} bytes that are neither JPEG nor PNG",
                    bytes.len()
                ),
            ))
        }
    };
    let undecodable = |e: image::ImageError| {
        ApiError::invalid(
            "invalid_image",
            field,
            format!("camera `{field}`: cannot decode the {format:?} image: {e}"),
        )
    };
    let (width, height) = ImageReader::with_format(Cursor::new(bytes), format)
        .into_dimensions()
        .map_err(undecodable)?;
    if policy == ImageSizePolicy::Exact && (width, height) != (camera.width, camera.height) {
        return Err(ApiError::invalid(
            "image_size_mismatch",
            field,
            format!(
                "camera `{field}`: image is {width}x{height}, its calibration is for {}x{}",
                camera.width, camera.height
            ),
        ));
    }
    let image = image::load_from_memory_with_format(bytes, format)
        .map_err(undecodable)?
        .into_rgb8();
    let [model_width, model_height] = model_size;
    if image.dimensions() == (model_width, model_height) {
        return Ok(image);
    }
    resize_for_model(&image, model_width, model_height)
        .map_err(|e| ApiError::internal(format!("camera `{field}`: {e:#}")))
}
