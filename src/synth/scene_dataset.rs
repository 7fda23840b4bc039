//! A whole synthetic dataset from a scene config: what `mcmot synth` writes, and what
//! `mcmot bench` renders for its own runs.
use super::{generate, SynthConfig, SynthFrame};
use crate::dataset::output_dir::ensure_empty_output;
use crate::dataset::SceneConfig;
use crate::geometry::Camera;
use anyhow::Result;
use std::path::Path;

/// The scene's cameras from its own calibration files, calibrated at the rendered size.
pub fn rendered_cameras(scene: &SceneConfig, width: u32, height: u32) -> Result<Vec<Camera>> {
    Ok(scene
        .load_cameras(&scene.calibration_root()?)?
        .iter()
        .map(|c| c.scaled_to(width, height))
        .collect())
}

/// Renders `scene` through `cameras` (at the rendered size) into `out`, which must be empty
/// or absent, on every core; `on_frame` is called after each finished frame.
pub fn write_dataset(
    scene: &SceneConfig,
    cameras: &[Camera],
    out: &Path,
    config: &SynthConfig,
    on_frame: &(dyn Fn() + Sync),
) -> Result<Vec<SynthFrame>> {
    config.validate()?;
    ensure_empty_output(out)?;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    generate(scene, cameras, out, config, threads, on_frame)
}
