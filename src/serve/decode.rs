//! One timestep's image parts → the model's input tensor, on a blocking thread (never on the
//! async runtime). Only JPEG and PNG are accepted; sizes are checked against the calibration
//! from the header, before any pixel is decoded.
use super::config::ImageSizePolicy;
use super::error::ApiError;
use super::viewer::preview::camera_frame;
use super::wire::CameraFrame;
use crate::geometry::Camera;
use crate::preprocess::{decode_at_least, fit, to_model_input};
use axum::body::Bytes;
use axum::http::StatusCode;
use image::{ImageFormat, ImageReader, RgbImage};
use std::io::Cursor;
use tch::Tensor;

/// The decoder threads' nice value, above the model worker's 0.
#[cfg(target_os = "linux")]
const DECODER_NICE: libc::c_int = 10;

/// Lowers this (short-lived, per-image) thread's priority: torch's OpenMP threads wait for each
/// other at every parallel region, so one preempted by a decoder stalls the whole model step,
/// while a decoder that waits for a gap only delays a timestep that is queued anyway.
fn yield_to_the_model() {
    #[cfg(target_os = "linux")]
    // SAFETY: setpriority with this thread's own id changes only its scheduling weight.
    unsafe {
        libc::setpriority(
            libc::PRIO_PROCESS,
            libc::gettid() as libc::id_t,
            DECODER_NICE,
        );
    }
}

/// Bounds on what one timestep's images may decode to, checked from their headers first.
#[derive(Debug, Clone, Copy)]
pub struct DecodeLimits {
    pub max_image_pixels: u64,
    pub max_request_pixels: u64,
}

/// A timestep's images as the model's input and, when asked for, as viewers' frames.
pub struct DecodedTimestep {
    pub input: Tensor,
    /// In camera order; empty unless asked for.
    pub frames: Vec<CameraFrame>,
}

/// `images[i]` is camera `cameras[i]`'s encoded image. Every header is read and checked
/// before any pixel is decoded; then cameras are decoded and resized in parallel, one thread
/// each: the model waits for the slowest camera, not for their sum. `with_frames`: each
/// decoded image is also downscaled for viewers, where it is still at full size.
pub fn decode_timestep(
    cameras: &[Camera],
    images: &[Bytes],
    policy: ImageSizePolicy,
    model_size: [u32; 2],
    limits: DecodeLimits,
    with_frames: bool,
) -> Result<DecodedTimestep, ApiError> {
    let formats = cameras
        .iter()
        .zip(images)
        .map(|(camera, bytes)| probe(camera, bytes, policy, limits))
        .collect::<Result<Vec<_>, ApiError>>()?;
    let total: u64 = formats.iter().map(|(_, pixels)| pixels).sum();
    if total > limits.max_request_pixels {
        return Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "too_many_pixels",
            format!(
                "this timestep's images have {total} pixels together; this service decodes at \
                 most {} a request (`max_request_pixels`)",
                limits.max_request_pixels
            ),
        )
        .with_field("images"));
    }
    let decoded = std::thread::scope(|scope| {
        let decoders: Vec<_> = cameras
            .iter()
            .zip(images)
            .zip(&formats)
            .map(|((camera, bytes), &(format, _))| {
                scope.spawn(move || {
                    yield_to_the_model();
                    decode_image(camera, bytes, format, model_size, with_frames)
                })
            })
            .collect();
        decoders
            .into_iter()
            .map(|decoder| {
                decoder
                    .join()
                    .unwrap_or_else(|_| Err(ApiError::internal("an image decoder thread panicked")))
            })
            .collect::<Result<Vec<(RgbImage, Option<CameraFrame>)>, ApiError>>()
    })?;
    let (decoded, frames): (Vec<RgbImage>, Vec<Option<CameraFrame>>) = decoded.into_iter().unzip();
    let [width, height] = model_size;
    let input = to_model_input(&decoded, width, height)
        .map_err(|e| ApiError::internal(format!("{e:#}")))?;
    Ok(DecodedTimestep {
        input,
        frames: frames.into_iter().flatten().collect(),
    })
}

/// One camera's image format and pixel count, from its header; every check that needs no
/// decoding: format, size against the calibration and the limits, a JPEG cut short.
fn probe(
    camera: &Camera,
    bytes: &[u8],
    policy: ImageSizePolicy,
    limits: DecodeLimits,
) -> Result<(ImageFormat, u64), ApiError> {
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
    let (width, height) = ImageReader::with_format(Cursor::new(bytes), format)
        .into_dimensions()
        .map_err(|e| undecodable(field, format, e))?;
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
    let pixels = width as u64 * height as u64;
    if pixels > limits.max_image_pixels {
        return Err(ApiError::invalid(
            "image_too_large",
            field,
            format!(
                "camera `{field}`: {width}x{height} is {pixels} pixels; this service takes at \
                 most {} an image (`max_image_pixels`)",
                limits.max_image_pixels
            ),
        ));
    }
    // The JPEG decoder fills a missing tail with grey rather than failing, so a file cut short
    // (no end-of-image marker) would be tracked as if it were whole.
    if format == ImageFormat::Jpeg && !ends_with_jpeg_eoi(bytes) {
        return Err(ApiError::invalid(
            "invalid_image",
            field,
            format!("camera `{field}`: the JPEG is truncated (no end-of-image marker)"),
        ));
    }
    Ok((format, pixels))
}

/// Whether the JPEG's last marker (before any zero padding) is EOI, FF D9.
fn ends_with_jpeg_eoi(bytes: &[u8]) -> bool {
    let end = bytes.iter().rposition(|&b| b != 0).map_or(0, |i| i + 1);
    bytes[..end].ends_with(&[0xFF, 0xD9])
}

fn undecodable(field: &str, format: ImageFormat, e: impl std::fmt::Display) -> ApiError {
    ApiError::invalid(
        "invalid_image",
        field,
        format!("camera `{field}`: cannot decode the {format:?} image: {e}"),
    )
}

/// One camera's image (probed), decoded and at the model's size, and its viewer frame.
fn decode_image(
    camera: &Camera,
    bytes: &[u8],
    format: ImageFormat,
    model_size: [u32; 2],
    with_frame: bool,
) -> Result<(RgbImage, Option<CameraFrame>), ApiError> {
    let field = camera.name.as_str();
    let [model_width, model_height] = model_size;
    // A JPEG decodes at the DCT scale that still covers the model's input.
    let image = decode_at_least(bytes, format, model_width, model_height)
        .map_err(|e| undecodable(field, format, format!("{e:#}")))?;
    // A frame is for looking at: one that cannot be made costs the viewer a picture, never
    // the client its answer.
    let frame = with_frame
        .then(|| camera_frame(field, &image))
        .and_then(|made| {
            made.inspect_err(
                |e| tracing::warn!(camera = field, error = %format!("{e:#}"), "no viewer frame"),
            )
            .ok()
        });
    let resized = fit(image, model_width, model_height)
        .map_err(|e| ApiError::internal(format!("camera `{field}`: {e:#}")))?;
    Ok((resized, frame))
}
