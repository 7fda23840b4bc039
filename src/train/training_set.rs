//! One dataset a run trains on: its cameras, the model's prepared scene for them, the cylinder
//! codec and BEV grid of its area, and its decoded frames. A run trains on several at once
//! (`--extra-data`), each with its own rig and area, so that one model learns many layouts.
use super::augment::AugmentConfig;
use super::sample_view::draw_view;
use crate::dataset::{Dataset, FrameAnnotation, Split};
use crate::geometry::Cylinder;
use crate::model::bev::BevGrid;
use crate::model::config::Architecture;
use crate::model::cylinder_codec::CylinderCodec;
use crate::model::mcmot::Mcmot;
use crate::model::scene::{SceneCache, SceneGeometry};
use crate::preprocess::{camera_indices, scene_geometry, to_model_bytes};
use anyhow::{bail, Result};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::path::Path;
use tch::{Kind, Tensor};

/// One sample's cameras when the recipe draws them (`sample_view.rs`).
pub struct SampleCameras {
    pub cache: SceneCache,
    /// Positions of the kept cameras in the set's camera list, to pick their images.
    pub positions: Tensor,
    /// Their indices in the dataset.
    pub indices: Vec<usize>,
}

pub struct TrainingSet {
    pub dataset: Dataset,
    pub cameras: Vec<usize>,
    pub cache: SceneCache,
    pub codec: CylinderCodec,
    pub grid: Option<BevGrid>,
    /// Decoded frames at the model's input size, as bytes (a quarter of floats' memory).
    images: HashMap<u32, Tensor>,
    /// Each frame's people as cylinders: fitting them to the boxes of every view was a tenth
    /// of a training step's time when it was redone for every sample.
    cylinders: HashMap<u32, Vec<(i64, Cylinder)>>,
}

impl TrainingSet {
    pub fn open(
        model: &Mcmot,
        data: &Path,
        scene: Option<&Path>,
        cameras: Option<&[String]>,
    ) -> Result<Self> {
        let dataset = Dataset::open(data, scene)?;
        if dataset.split(Split::Train).is_empty() {
            bail!(
                "dataset {}: no training frames (annotations_positions/ is empty or missing)",
                dataset.root.display()
            );
        }
        let cameras = camera_indices(&dataset, cameras)?;
        let geometry = scene_geometry(&dataset, &cameras)?;
        let cache = model.prepare(&geometry)?;
        let codec = model.codec(&geometry);
        let grid = (model.config().architecture == Architecture::Bev)
            .then(|| BevGrid::new(geometry.area, model.config().bev().cell_size));
        Ok(Self {
            dataset,
            cameras,
            cache,
            codec,
            grid,
            images: HashMap::new(),
            cylinders: HashMap::new(),
        })
    }

    pub fn train_frames(&self) -> &[FrameAnnotation] {
        self.dataset.split(Split::Train)
    }

    /// The frame's images of the set's cameras, [V, 3, H, W] in [0, 1].
    pub fn frame_images(&mut self, model: &Mcmot, frame: u32) -> Result<Tensor> {
        if !self.images.contains_key(&frame) {
            let [w, h] = model.config().image_size;
            let images = self
                .cameras
                .iter()
                .map(|&c| self.dataset.load_image(frame, c))
                .collect::<Result<Vec<_>>>()?;
            self.images.insert(frame, to_model_bytes(&images, w, h)?);
        }
        Ok(self.images[&frame].to_kind(Kind::Float) / 255.0)
    }

    /// Normalized targets of the people `cameras` see: a model cannot learn to find someone
    /// none of its cameras shows (the single-view ablation trains on one).
    pub fn targets(&mut self, frame: &FrameAnnotation, cameras: &[usize]) -> Vec<(i64, [f64; 4])> {
        let seen: Vec<i64> = frame
            .persons
            .iter()
            .filter(|p| cameras.iter().any(|&c| p.views[c].is_some()))
            .map(|p| p.person_id)
            .collect();
        let dataset = &self.dataset;
        self.cylinders
            .entry(frame.frame)
            .or_insert_with(|| dataset.targets(frame))
            .iter()
            .filter(|(id, _)| seen.contains(id))
            .map(|(id, c)| (*id, self.codec.encode(c).map(|v| v.clamp(0.0, 1.0))))
            .collect()
    }

    /// The sample's own cameras and calibrations when the recipe augments them; `None` (the
    /// set's cameras as calibrated) otherwise, drawing nothing.
    pub fn draw_sample_cameras(
        &self,
        model: &Mcmot,
        augment: &AugmentConfig,
        rng: &mut ChaCha8Rng,
    ) -> Result<Option<SampleCameras>> {
        if !augment.is_geometric() {
            return Ok(None);
        }
        let run_cameras: Vec<_> = self
            .cameras
            .iter()
            .map(|&c| self.dataset.cameras[c].clone())
            .collect();
        let area = &self.dataset.scene.area;
        let view = draw_view(augment, &run_cameras, area, rng)?;
        let indices: Vec<usize> = view.positions.iter().map(|&p| self.cameras[p]).collect();
        let scene = SceneGeometry::with_camera_slots(
            view.cameras,
            *area,
            indices.iter().map(|&i| i as i64).collect(),
        )?;
        let positions: Vec<i64> = view.positions.iter().map(|&p| p as i64).collect();
        Ok(Some(SampleCameras {
            cache: model.prepare(&scene)?,
            positions: Tensor::from_slice(&positions).to_device(model.device()),
            indices,
        }))
    }
}
