//! A dataset in the WILDTRACK layout: `Image_subsets/{camera}/{frame}.png|jpg`,
//! `annotations_positions/{frame}.json`, `calibrations/{intrinsic,extrinsic}/` (docs/design.md §6).
//! Annotations are read eagerly (small); images only when asked for.
use super::annotation::read_annotation;
use super::scene::DATASET_SCENE_FILE;
use super::scene_check::{check_against_own, check_image_size};
use super::targets::person_target;
use super::{FrameAnnotation, SceneConfig, Split};
use crate::geometry::{Camera, Cylinder};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

pub const IMAGE_DIR: &str = "Image_subsets";
pub const ANNOTATION_DIR: &str = "annotations_positions";
pub const CALIBRATION_DIR: &str = "calibrations";
const IMAGE_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];
/// Frame-number paddings seen in the wild: WILDTRACK 8 digits, MultiviewX 4 (images), 5 (json).
const FRAME_PADDINGS: [usize; 4] = [8, 4, 5, 0];

#[derive(Debug, Clone)]
pub struct Dataset {
    pub root: PathBuf,
    pub scene: SceneConfig,
    /// In scene order, at the scene's image size, translations in metres.
    pub cameras: Vec<Camera>,
    /// Sorted by frame number.
    pub frames: Vec<FrameAnnotation>,
}

impl Dataset {
    /// Opens `root` with the given scene config, or the dataset's own `scene.toml`.
    pub fn open(root: &Path, scene: Option<&Path>) -> Result<Self> {
        if !root.is_dir() {
            bail!("dataset {}: not a directory", root.display());
        }
        let own_scene = root.join(DATASET_SCENE_FILE);
        let scene_file = match scene {
            Some(file) => file.to_path_buf(),
            None if own_scene.is_file() => own_scene.clone(),
            None => bail!(
                "dataset {}: no {DATASET_SCENE_FILE} in it; pass a scene config with --scene \
                 (e.g. configs/scenes/wildtrack.toml)",
                root.display()
            ),
        };
        let scene = SceneConfig::read(&scene_file)?;
        if scene_file != own_scene && own_scene.is_file() {
            check_against_own(&scene, &SceneConfig::read(&own_scene)?)?;
        }
        let cameras = scene.load_cameras(&root.join(CALIBRATION_DIR))?;
        let frames = read_frames(root, &scene)?;
        let dataset = Self {
            root: root.to_path_buf(),
            scene,
            cameras,
            frames,
        };
        dataset.check_image_sizes()?;
        Ok(dataset)
    }

    /// The first frame's images (where the dataset has them: scoring needs none) have the
    /// size the scene is calibrated for.
    fn check_image_sizes(&self) -> Result<()> {
        let Some(first) = self.frames.first() else {
            return Ok(());
        };
        for (index, camera) in self.cameras.iter().enumerate() {
            if let Ok(image) = self.image_path(first.frame, index) {
                check_image_size(&self.scene, &camera.name, &image)?;
            }
        }
        Ok(())
    }

    pub fn split(&self, split: Split) -> &[FrameAnnotation] {
        &self.frames[split.range(self.frames.len())]
    }

    pub fn camera_index(&self, id: &str) -> Option<usize> {
        self.cameras.iter().position(|c| c.name == id)
    }

    /// The 3D target of every person at a frame that has one, as (person id, cylinder).
    pub fn targets(&self, frame: &FrameAnnotation) -> Vec<(i64, Cylinder)> {
        frame
            .persons
            .iter()
            .filter_map(|p| {
                Some((
                    p.person_id,
                    person_target(&self.cameras, &self.scene.grid, p)?,
                ))
            })
            .collect()
    }

    /// The image file of one camera at one frame.
    pub fn image_path(&self, frame: u32, camera: usize) -> Result<PathBuf> {
        let id = &self.cameras[camera].name;
        let dir = self.root.join(IMAGE_DIR).join(id);
        FRAME_PADDINGS
            .iter()
            .flat_map(|&pad| IMAGE_EXTENSIONS.map(|ext| dir.join(format!("{frame:0pad$}.{ext}"))))
            .find(|p| p.is_file())
            .with_context(|| {
                format!(
                    "dataset {}: no image for camera {id} at frame {frame} in {}",
                    self.root.display(),
                    dir.display()
                )
            })
    }

    /// The image files at `frame` of those of `cameras` that have one, as (position in
    /// `cameras`, path): a camera that dropped the frame has none, and the frame is tracked
    /// from the others. An error when none has one.
    pub fn present_images(&self, frame: u32, cameras: &[usize]) -> Result<Vec<(usize, PathBuf)>> {
        let present: Vec<(usize, PathBuf)> = cameras
            .iter()
            .enumerate()
            .filter_map(|(i, &camera)| Some((i, self.image_path(frame, camera).ok()?)))
            .collect();
        if present.is_empty() {
            bail!(
                "dataset {}: no camera has an image at frame {frame}",
                self.root.display()
            );
        }
        Ok(present)
    }

    pub fn load_image(&self, frame: u32, camera: usize) -> Result<image::RgbImage> {
        read_rgb_image(&self.image_path(frame, camera)?)
    }
}

/// An image file as RGB.
pub fn read_rgb_image(path: &Path) -> Result<image::RgbImage> {
    let img = image::open(path).with_context(|| format!("cannot decode {}", path.display()))?;
    Ok(img.to_rgb8())
}

fn read_frames(root: &Path, scene: &SceneConfig) -> Result<Vec<FrameAnnotation>> {
    let dir = root.join(ANNOTATION_DIR);
    if !dir.is_dir() {
        return Ok(Vec::new());
    }
    let mut frames = Vec::new();
    for entry in
        std::fs::read_dir(&dir).with_context(|| format!("cannot list {}", dir.display()))?
    {
        let path = entry?.path();
        if path.extension().and_then(|e| e.to_str()) != Some("json") {
            continue;
        }
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default();
        let frame: u32 = stem
            .parse()
            .with_context(|| format!("{}: file name is not a frame number", path.display()))?;
        let persons = read_annotation(
            &path,
            scene.cameras.len(),
            scene.image_width,
            scene.image_height,
        )?;
        frames.push(FrameAnnotation { frame, persons });
    }
    frames.sort_by_key(|f| f.frame);
    Ok(frames)
}
