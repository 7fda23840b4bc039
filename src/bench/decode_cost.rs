//! What the service pays per camera frame before the model: JPEG decode and resize to the
//! model's input, on full-HD frames, through the service's own decode path.
use super::timing::Timings;
use crate::geometry::Camera;
use crate::serve::config::ImageSizePolicy;
use crate::serve::decode::{decode_timestep, DecodeLimits};
use anyhow::{bail, Context, Result};
use axum::body::Bytes;
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The bench decodes whatever frames it is given.
const UNLIMITED: DecodeLimits = DecodeLimits {
    max_image_pixels: u64::MAX,
    max_request_pixels: u64::MAX,
};

#[derive(Debug, Clone, Serialize)]
pub struct DecodeCost {
    pub source: String,
    pub source_size: [u32; 2],
    pub model_size: [u32; 2],
    pub cameras: usize,
    /// One camera's frame: decode + resize + to tensor.
    pub per_frame: Timings,
    /// All cameras of one timestep, as the service decodes them.
    pub per_timestep: Timings,
}

/// `jpegs` are cycled over `cameras` camera slots (a timestep of that many cameras).
pub fn measure(
    jpegs: &[PathBuf],
    cameras: usize,
    model_size: [u32; 2],
    runs: usize,
) -> Result<DecodeCost> {
    if jpegs.is_empty() {
        bail!("decode bench: no JPEG frames to decode");
    }
    let encoded: Vec<Bytes> = jpegs
        .iter()
        .cycle()
        .take(cameras)
        .map(|path| {
            std::fs::read(path)
                .map(Bytes::from)
                .with_context(|| format!("cannot read {}", path.display()))
        })
        .collect::<Result<_>>()?;
    let (width, height) = image::image_dimensions(&jpegs[0])
        .with_context(|| format!("cannot read the size of {}", jpegs[0].display()))?;
    // Only names and sizes matter to decoding; the poses are placeholders.
    let slots = (0..cameras)
        .map(|i| placeholder_camera(i, width, height))
        .collect::<Result<Vec<_>>>()?;
    let decode = |cameras: &[Camera], images: &[Bytes]| {
        decode_timestep(
            cameras,
            images,
            ImageSizePolicy::Resize,
            model_size,
            UNLIMITED,
            false,
        )
        .map_err(|e| anyhow::anyhow!("{}", e.message))
    };
    let mut camera = 0;
    let per_frame = Timings::measure(1, runs * cameras, || {
        camera = (camera + 1) % cameras;
        decode(&slots[camera..=camera], &encoded[camera..=camera])
    })?;
    let per_timestep = Timings::measure(1, runs, || decode(&slots, &encoded))?;
    Ok(DecodeCost {
        source: jpegs[0]
            .parent()
            .unwrap_or(Path::new("."))
            .display()
            .to_string(),
        source_size: [width, height],
        model_size,
        cameras,
        per_frame,
        per_timestep,
    })
}

fn placeholder_camera(index: usize, width: u32, height: u32) -> Result<Camera> {
    let k = Matrix3::new(
        1000.0,
        0.0,
        width as f64 / 2.0,
        0.0,
        1000.0,
        height as f64 / 2.0,
        0.0,
        0.0,
        1.0,
    );
    Ok(Camera::new(
        format!("C{}", index + 1),
        k,
        [0.0; 5],
        Vector3::zeros(),
        Vector3::new(0.0, 0.0, 10.0),
        width,
        height,
    )?)
}
