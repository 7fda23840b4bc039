//! The learned appearance's training data: every annotated person's crop in every camera of
//! every training frame (`appearance::view_crops`), taken once at the start of a run, as bytes.
//! A person's cylinder is moved by a small random error first, since the tracker crops at
//! detections, not at the truth.
use super::appearance_config::AppearanceRecipe;
use super::training_set::TrainingSet;
use crate::appearance::{view_crops, Frames};
use crate::geometry::Cylinder;
use crate::model::mcmot::Mcmot;
use anyhow::{bail, Result};
use indicatif::ProgressBar;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use tch::{Kind, Tensor};

/// One sequence's crops, in frame order.
pub struct CropSequence {
    /// [N, CROP_CHANNELS, CROP_ROWS, CROP_COLUMNS] as bytes (values × 255).
    pub crops: Tensor,
    /// The person each crop shows (the dataset's id).
    pub person: Vec<i64>,
    /// The camera each crop comes from.
    pub camera: Vec<i64>,
    /// `frame_start[f]..frame_start[f + 1]` are the crops of training frame f.
    pub frame_start: Vec<usize>,
}

impl CropSequence {
    pub fn frames(&self) -> usize {
        self.frame_start.len() - 1
    }

    /// The crops of training frames `first..last`.
    pub fn span(&self, first: usize, last: usize) -> std::ops::Range<usize> {
        self.frame_start[first]..self.frame_start[last]
    }

    /// Takes the crops of every training frame of `set`.
    pub fn extract(
        model: &Mcmot,
        set: &mut TrainingSet,
        recipe: &AppearanceRecipe,
        rng: &mut ChaCha8Rng,
        bar: &ProgressBar,
    ) -> Result<Self> {
        let frames = set.train_frames().to_vec();
        let mut crops = Vec::with_capacity(frames.len());
        let (mut person, mut camera, mut frame_start) = (Vec::new(), Vec::new(), vec![0]);
        for frame in &frames {
            let images = Frames::from_tensor(&set.frame_images(model, frame.frame)?)?;
            let (ids, cylinders): (Vec<i64>, Vec<Cylinder>) = set
                .dataset
                .targets(frame)
                .into_iter()
                .map(|(id, cylinder)| (id, jittered(cylinder, recipe, rng)))
                .unzip();
            let scores = vec![1.0; cylinders.len()];
            let taken = view_crops(&cylinders, &scores, 0.0, &images, &set.cache.cameras)?;
            person.extend(taken.detection.iter().map(|&d| ids[d]));
            camera.extend(taken.camera.iter().map(|&c| c as i64));
            frame_start.push(person.len());
            if !taken.is_empty() {
                crops.push((taken.to_tensor() * 255.0).round().to_kind(Kind::Uint8));
            }
            bar.inc(1);
        }
        if crops.is_empty() {
            bail!(
                "dataset {}: no camera shows any annotated person",
                set.dataset.root.display()
            );
        }
        Ok(Self {
            crops: Tensor::cat(&crops, 0),
            person,
            camera,
            frame_start,
        })
    }
}

fn jittered(cylinder: Cylinder, recipe: &AppearanceRecipe, rng: &mut ChaCha8Rng) -> Cylinder {
    let mut normal = || -> f64 { StandardNormal.sample(rng) };
    let size = 1.0 + recipe.size_jitter * normal();
    Cylinder {
        x: cylinder.x + recipe.position_jitter * normal(),
        y: cylinder.y + recipe.position_jitter * normal(),
        height: cylinder.height * size.max(0.5),
        radius: cylinder.radius * size.max(0.5),
    }
}

/// A step's frames: `count` distinct training frames within `window` of each other.
pub fn draw_frames(frames: usize, count: usize, window: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let window = window.min(frames);
    let first = rng.random_range(0..=frames - window);
    rand::seq::index::sample(rng, window, count.min(window))
        .into_iter()
        .map(|i| first + i)
        .collect()
}
