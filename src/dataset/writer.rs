//! Writes a dataset in the WILDTRACK layout, with calibrations in metres and its own
//! `scene.toml`, so that `Dataset::open(root, None)` reads it back.
use super::annotation::write_annotation;
use super::scene::DATASET_SCENE_FILE;
use super::wildtrack::{ANNOTATION_DIR, CALIBRATION_DIR, IMAGE_DIR};
use super::{PersonAnnotation, SceneConfig};
use crate::geometry::calibration::{
    write_extrinsics, write_intrinsics, ExtrinsicStyle, Extrinsics, Intrinsics,
};
use crate::geometry::Camera;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

pub struct DatasetWriter {
    root: PathBuf,
    camera_ids: Vec<String>,
}

impl DatasetWriter {
    /// Creates the folders and writes the calibration of `cameras` (all at one image size)
    /// and a `scene.toml` derived from `scene` for that size, in metres.
    pub fn create(root: &Path, scene: &SceneConfig, cameras: &[Camera]) -> Result<Self> {
        let first = cameras
            .first()
            .context("a dataset needs at least one camera")?;
        let mut own_scene = scene.clone();
        own_scene.calibrations = None;
        own_scene.metres_per_unit = 1.0;
        own_scene.image_width = first.width;
        own_scene.image_height = first.height;
        let calib = root.join(CALIBRATION_DIR);
        let intr_dir = calib.join(&own_scene.intrinsic_dir);
        let extr_dir = calib.join(&own_scene.extrinsic_dir);
        for dir in [&intr_dir, &extr_dir, &root.join(ANNOTATION_DIR)] {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
        }
        for (camera, entry) in cameras.iter().zip(&own_scene.cameras) {
            std::fs::create_dir_all(root.join(IMAGE_DIR).join(&entry.id))?;
            let intrinsics = Intrinsics {
                k: camera.k,
                distortion: camera.distortion,
            };
            write_intrinsics(
                &intr_dir.join(format!("intr_{}.xml", entry.file)),
                &intrinsics,
            )?;
            let extrinsics = Extrinsics {
                rvec: camera.rvec,
                tvec: camera.tvec,
            };
            let file = extr_dir.join(format!("extr_{}.xml", entry.file));
            write_extrinsics(&file, &extrinsics, ExtrinsicStyle::BareText)?;
        }
        own_scene.write(&root.join(DATASET_SCENE_FILE))?;
        Ok(Self {
            root: root.to_path_buf(),
            camera_ids: own_scene.camera_ids(),
        })
    }

    pub fn write_annotation(&self, frame: u32, persons: &[PersonAnnotation]) -> Result<()> {
        write_annotation(&self.annotation_path(frame), persons)
    }

    pub fn annotation_path(&self, frame: u32) -> PathBuf {
        self.root
            .join(ANNOTATION_DIR)
            .join(format!("{frame:08}.json"))
    }

    /// Where the PNG of camera `camera` (scene order) at `frame` goes.
    pub fn image_path(&self, frame: u32, camera: usize) -> PathBuf {
        self.root
            .join(IMAGE_DIR)
            .join(&self.camera_ids[camera])
            .join(format!("{frame:08}.png"))
    }
}
