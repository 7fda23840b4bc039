//! One timestep's image parts → the model's input tensor, on a blocking thread (never on the
//! async runtime). Only JPEG and PNG are accepted; sizes are checked against the calibration
//! from the header, before any pixel is decoded.
use super::config::ImageSizePolicy;
use super::error::ApiError;
use crate::geometry::Camera;
use crate::track::frames::to_model_input;
use axum::body::Bytes;
use axum::http::StatusCode;
use image::{ImageFormat, ImageReader, RgbImage};
use std::io::Cursor;
use tch::Tensor;

/// `images[i]` is camera `cameras[i]`'s encoded image.
pub fn decode_timestep(
    cameras: &[Camera],
    images: &[Bytes],
    policy: ImageSizePolicy,
    model_size: [u32; 2],
) -> Result<Tensor, ApiError> {
    let decoded = cameras
        .iter()
        .zip(images)
        .map(|(camera, bytes)| decode_image(camera, bytes, policy))
        .collect::<Result<Vec<RgbImage>, ApiError>>()?;
    let [width, height] = model_size;
    to_model_input(&decoded, width, height).map_err(|e| ApiError::internal(format!("{e:#}")))
}

fn decode_image(
    camera: &Camera,
    bytes: &[u8],
    policy: ImageSizePolicy,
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
    let image = image::load_from_memory_with_format(bytes, format).map_err(undecodable)?;
    Ok(image.to_rgb8())
}
