//! A scene config (`configs/scenes/*.toml`): camera names, calibration layout and units,
//! the positionID grid and the ground area of one multi-camera site.
use super::scene_check::check_calibration;
use super::Grid;
use crate::geometry::calibration::{read_extrinsics, read_intrinsics};
use crate::geometry::{Area, Camera};
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The file a dataset may carry at its root to describe itself (synth writes one).
pub const DATASET_SCENE_FILE: &str = "scene.toml";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneCamera {
    /// The id used by the API and in `Image_subsets/{id}`, e.g. `C1`.
    pub id: String,
    /// The calibration file stem: `intr_{file}.xml`, `extr_{file}.xml`.
    pub file: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneConfig {
    pub name: String,
    /// Calibration directory relative to the config file; needed only where no dataset
    /// supplies its own `calibrations/` (synth, serve).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibrations: Option<PathBuf>,
    pub intrinsic_dir: String,
    pub extrinsic_dir: String,
    /// Scale from the calibration files' translation units to metres (WILDTRACK: 0.01).
    pub metres_per_unit: f64,
    /// Image size the calibration is for.
    pub image_width: u32,
    pub image_height: u32,
    pub cameras: Vec<SceneCamera>,
    pub grid: Grid,
    pub area: Area,
    /// The world frame is left-handed (MultiviewX, rendered in Unity); see `Camera`.
    #[serde(default)]
    pub left_handed_world: bool,
    /// Where the file was read from, to resolve `calibrations`.
    #[serde(skip)]
    pub source: Option<PathBuf>,
}

impl SceneConfig {
    pub fn read(file: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(file).with_context(|| {
            // The defaults (configs/scenes/...) are relative to the repository's root.
            let hint = if file.is_relative() && !file.exists() {
                " (a relative path is read from the current directory: run from the \
                 repository's root or pass --scene with the file's full path)"
            } else {
                ""
            };
            format!("cannot read scene config {}{hint}", file.display())
        })?;
        let mut scene: SceneConfig = toml::from_str(&text)
            .with_context(|| format!("invalid scene config {}", file.display()))?;
        scene.source = Some(file.to_path_buf());
        scene
            .validate()
            .with_context(|| format!("invalid scene config {}", file.display()))?;
        Ok(scene)
    }

    pub fn write(&self, file: &Path) -> Result<()> {
        let text = toml::to_string_pretty(self).context("cannot serialize scene config")?;
        std::fs::write(file, text).with_context(|| format!("cannot write {}", file.display()))
    }

    fn validate(&self) -> Result<()> {
        if self.cameras.is_empty() {
            bail!("field `cameras`: at least one camera is needed");
        }
        for (i, cam) in self.cameras.iter().enumerate() {
            if self.cameras[..i].iter().any(|c| c.id == cam.id) {
                bail!("field `cameras`: camera id `{}` appears twice", cam.id);
            }
        }
        if !(self.metres_per_unit.is_finite() && self.metres_per_unit > 0.0) {
            bail!("field `metres_per_unit`: must be a positive number");
        }
        if self.image_width == 0 || self.image_height == 0 {
            bail!("fields `image_width`/`image_height`: must be positive");
        }
        if !self.area.is_valid() {
            bail!("field `area`: needs finite xmin < xmax and ymin < ymax");
        }
        self.grid.validate()
    }

    /// The scene's own calibration directory, resolved against the config file.
    pub fn calibration_root(&self) -> Result<PathBuf> {
        let rel = self
            .calibrations
            .as_ref()
            .with_context(|| format!("scene `{}`: field `calibrations` is not set", self.name))?;
        let base = self
            .source
            .as_ref()
            .and_then(|s| s.parent())
            .unwrap_or(Path::new("."));
        Ok(base.join(rel))
    }

    /// Loads every camera from a `calibrations/` directory, converted to metres.
    pub fn load_cameras(&self, calibration_root: &Path) -> Result<Vec<Camera>> {
        self.cameras
            .iter()
            .map(|cam| {
                let intr_file = calibration_root
                    .join(&self.intrinsic_dir)
                    .join(format!("intr_{}.xml", cam.file));
                let extr_file = calibration_root
                    .join(&self.extrinsic_dir)
                    .join(format!("extr_{}.xml", cam.file));
                let intrinsics = read_intrinsics(&intr_file)?;
                let extrinsics = read_extrinsics(&extr_file)?;
                let camera = Camera::new(
                    cam.id.clone(),
                    intrinsics.k,
                    intrinsics.distortion,
                    extrinsics.rvec,
                    extrinsics.tvec * self.metres_per_unit,
                    self.image_width,
                    self.image_height,
                )
                .with_context(|| format!("camera from {}", extr_file.display()))?;
                let camera = if self.left_handed_world {
                    camera.in_left_handed_world()
                } else {
                    camera
                };
                check_calibration(self, &camera, calibration_root)?;
                Ok(camera)
            })
            .collect()
    }

    pub fn camera_ids(&self) -> Vec<String> {
        self.cameras.iter().map(|c| c.id.clone()).collect()
    }
}
