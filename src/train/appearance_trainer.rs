//! `mcmot train-appearance`: trains the learned appearance head (`model::appearance_head`) of a
//! frozen checkpoint on its training renders' crops (docs/training.md). A step draws a few
//! frames of one sequence close in time, casts each camera's crops with its own random
//! colours, and pulls each person's crops together across cameras and time with a supervised
//! contrastive loss. Nothing else in the checkpoint changes.
use super::appearance_config::{AppearanceRecipe, CropAugment};
use super::appearance_set::{draw_frames, CropSequence};
use super::association_loss::supervised_contrastive;
use super::optimizer::AdamW;
use super::run_log::{progress_bar, StepLog};
use super::training_set::TrainingSet;
use super::weighted_pick::pick_by_weight;
use crate::model::checkpoint::{load_adding, read_config};
use crate::model::mcmot::Mcmot;
use crate::track::config::{TrackerConfig, TrackerKind};
use crate::track::stored_config::{read_tracker_config, save_with_tracker};
use anyhow::{bail, Context, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::path::{Path, PathBuf};
use tch::{Device, Kind, Tensor};

pub const APPEARANCE_CHECKPOINT: &str = "appearance.safetensors";
pub const APPEARANCE_LOG: &str = "appearance-log.jsonl";

pub struct AppearanceOptions {
    pub init: PathBuf,
    pub data: Vec<PathBuf>,
    pub out: PathBuf,
    pub progress: bool,
    pub device: Device,
}

/// One optimizer step's loss, crops and time.
#[derive(Debug, Clone, Serialize)]
pub struct AppearanceStep {
    pub step: u64,
    pub loss: f64,
    pub crops: usize,
    pub seconds: f64,
}

pub struct AppearanceTrainer {
    recipe: AppearanceRecipe,
    model: Mcmot,
    sequences: Vec<CropSequence>,
    tracker: TrackerConfig,
}

impl AppearanceTrainer {
    pub fn new(recipe: AppearanceRecipe, options: &AppearanceOptions) -> Result<Self> {
        let mut model_config = read_config(&options.init).context("--init")?;
        model_config.appearance = Some(recipe.head.clone());
        model_config.validate()?;
        tch::manual_seed(recipe.seed as i64);
        let model = Mcmot::new(model_config, options.device)?;
        load_adding(&model, &options.init, is_appearance_parameter).context("--init")?;
        let tracker = appearance_tracker(&options.init)?;
        let mut rng = ChaCha8Rng::seed_from_u64(recipe.seed);
        let mut sequences = Vec::new();
        for data in &options.data {
            let mut set = TrainingSet::open(&model, data, None, None)
                .with_context(|| format!("dataset {}", data.display()))?;
            let bar = progress_bar(
                options.progress,
                set.train_frames().len() as u64,
                "training appearance",
                "crops",
            );
            bar.set_message(data.display().to_string());
            sequences.push(CropSequence::extract(
                &model, &mut set, &recipe, &mut rng, &bar,
            )?);
            bar.finish_and_clear();
        }
        std::fs::create_dir_all(&options.out)
            .with_context(|| format!("cannot create {}", options.out.display()))?;
        Ok(Self {
            recipe,
            model,
            sequences,
            tracker,
        })
    }

    pub fn model(&self) -> &Mcmot {
        &self.model
    }

    /// Runs the recipe and saves the checkpoint; returns every step's loss and time.
    pub fn train(&mut self, options: &AppearanceOptions) -> Result<Vec<AppearanceStep>> {
        let parameters: Vec<(String, Tensor)> = self
            .model
            .var_store()
            .variables()
            .into_iter()
            .filter(|(name, _)| is_appearance_parameter(name))
            .collect();
        let mut optimizer = AdamW::new(self.recipe.optimizer, parameters);
        let mut rng = ChaCha8Rng::seed_from_u64(self.recipe.seed.wrapping_add(1));
        let mut log = StepLog::create(&options.out.join(APPEARANCE_LOG))?;
        let bar = progress_bar(
            options.progress,
            self.recipe.steps,
            "training appearance",
            "steps",
        );
        let mut steps = Vec::new();
        let mut step = 0;
        while step < self.recipe.steps {
            let start = std::time::Instant::now();
            let (crops, labels) = self.draw_batch(&mut rng, options.device);
            let head = self.model.appearance().expect("the model has the head");
            let Some(loss) =
                supervised_contrastive(&head.forward(&crops), &labels, self.recipe.temperature)
            else {
                continue; // nobody twice in these frames
            };
            let value = loss.double_value(&[]);
            if !value.is_finite() {
                bail!("step {}: the loss is {value}", step + 1);
            }
            optimizer.zero_grad();
            loss.backward();
            optimizer.step();
            step += 1;
            let record = AppearanceStep {
                step,
                loss: value,
                crops: crops.size()[0] as usize,
                seconds: start.elapsed().as_secs_f64(),
            };
            log.write(&record)?;
            bar.set_message(format!("loss {value:.3}"));
            bar.inc(1);
            steps.push(record);
        }
        bar.finish_and_clear();
        save_with_tracker(
            &self.model,
            &self.tracker,
            &options.out.join(APPEARANCE_CHECKPOINT),
        )?;
        Ok(steps)
    }

    /// A step's crops (as floats, cast) and their people: a sequence drawn by its frames, and
    /// `frames` of its frames within `window`.
    fn draw_batch(&self, rng: &mut ChaCha8Rng, device: Device) -> (Tensor, Tensor) {
        let weights: Vec<usize> = self.sequences.iter().map(|s| s.frames()).collect();
        let sequence = &self.sequences[pick_by_weight(&weights, rng)];
        let frames = draw_frames(
            sequence.frames(),
            self.recipe.frames,
            self.recipe.window,
            rng,
        );
        let indices: Vec<i64> = frames
            .iter()
            .flat_map(|&f| sequence.span(f, f + 1))
            .map(|i| i as i64)
            .collect();
        let index = Tensor::from_slice(&indices);
        let crops = sequence.crops.index_select(0, &index).to_kind(Kind::Float) / 255.0;
        let cameras: Vec<i64> = indices
            .iter()
            .map(|&i| sequence.camera[i as usize])
            .collect();
        let people: Vec<i64> = indices
            .iter()
            .map(|&i| sequence.person[i as usize])
            .collect();
        let crops = cast(&crops, &cameras, &self.recipe.augment, rng);
        (
            crops.to_device(device),
            Tensor::from_slice(&people).to_device(device),
        )
    }
}

/// `crops` [N, 4, rows, columns] with each camera's own random colours: gamma, then a gain
/// per channel, then noise, on the samples shown only.
pub fn cast(
    crops: &Tensor,
    cameras: &[i64],
    augment: &CropAugment,
    rng: &mut ChaCha8Rng,
) -> Tensor {
    let count = cameras.iter().copied().max().map_or(0, |c| c + 1) as usize;
    let mut uniform = |[low, high]: [f64; 2]| {
        if low < high {
            rng.random_range(low..high)
        } else {
            low
        }
    };
    let per_camera: Vec<([f32; 3], f32)> = (0..count)
        .map(|_| {
            let brightness = uniform(augment.brightness);
            let gains =
                std::array::from_fn(|_| (uniform(augment.channel_gain) * brightness) as f32);
            (gains, uniform(augment.gamma) as f32)
        })
        .collect();
    let gains: Vec<f32> = cameras
        .iter()
        .flat_map(|&c| per_camera[c as usize].0)
        .collect();
    let gammas: Vec<f32> = cameras.iter().map(|&c| per_camera[c as usize].1).collect();
    let n = cameras.len() as i64;
    let gains = Tensor::from_slice(&gains).view([n, 3, 1, 1]);
    let gammas = Tensor::from_slice(&gammas).view([n, 1, 1, 1]);
    let shown = crops.narrow(1, 3, 1);
    let colours = crops.narrow(1, 0, 3).clamp(0.0, 1.0).pow(&gammas) * gains;
    let noisy = &colours + colours.randn_like() * augment.noise;
    Tensor::cat(&[noisy.clamp(0.0, 1.0) * &shown, shown.shallow_clone()], 1)
}

/// A parameter of the appearance head, which a checkpoint without it lacks.
pub fn is_appearance_parameter(name: &str) -> bool {
    name.starts_with("appearance.")
}

/// The tracker the trained checkpoint stores: the init checkpoint's `sort-heatmap` config
/// with the colour looks off and the embedding on, until `mcmot tune` chooses its knobs.
fn appearance_tracker(init: &Path) -> Result<TrackerConfig> {
    let mut tracker = match read_tracker_config(init, Some(TrackerKind::SortHeatmap)) {
        Ok(TrackerConfig::SortHeatmap(config)) => config,
        _ => Default::default(),
    };
    tracker.looks = Default::default();
    tracker.learned.embedding_weight = 2.0;
    Ok(TrackerConfig::SortHeatmap(tracker))
}
