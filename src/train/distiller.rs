//! `mcmot distill`: trains a cheaper backbone (the student) to reproduce a checkpoint's own
//! backbone (the teacher) at the neck's output, the 64-channel stride-8 map per camera that
//! the lift and everything after it read (docs/training.md, "A cheaper backbone"). The
//! student's checkpoint is the teacher's with the body swapped: its neck starts from the
//! teacher's (same shapes), and every tensor after the backbone and the tracker config are
//! copied unchanged.
//!
//! The teacher's targets are computed as the step needs them, not read from a cache: each
//! step draws a new photometric augmentation of a random timestep, so a cached render would
//! be read about once and save nothing (it would also take 1.8 MB of f16 a timestep).
use super::distill_config::DistillRecipe;
use super::distill_loss::{masked_unexplained_variance, unexplained_variance};
use super::optimizer::AdamW;
use super::run_log::{progress_bar, StepLog};
use super::weighted_pick::pick_by_weight;
use crate::dataset::{Dataset, Split};
use crate::model::bev::BevSamplingGrid;
use crate::model::checkpoint::{load_for_inference, load_partial, read_config};
use crate::model::mcmot::Mcmot;
use crate::preprocess::{camera_indices, scene_geometry, to_model_input};
use crate::track::config::TrackerConfig;
use crate::track::stored_config::{read_tracker_config, save_with_tracker};
use anyhow::{bail, Context, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::path::{Path, PathBuf};
use tch::{Device, Kind, Tensor};

pub const STUDENT_CHECKPOINT: &str = "student.safetensors";
pub const DISTILL_LOG: &str = "distill-log.jsonl";

/// The body of a backbone: the part a student replaces.
const BODY: &str = "backbone.0.body.";

pub struct DistillOptions {
    pub teacher: PathBuf,
    pub data: Vec<PathBuf>,
    pub out: PathBuf,
    pub progress: bool,
    pub device: Device,
}

/// One optimizer step's loss, images and time.
#[derive(Debug, Clone, Serialize)]
pub struct DistillStep {
    pub step: u64,
    pub loss: f64,
    pub images: i64,
    pub seconds: f64,
}

/// The loss over the whole map and at what the lift reads (`None` for a `global` teacher,
/// which has no lift).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct DistillLosses {
    pub map: f64,
    pub lift: Option<f64>,
}

/// The held-out losses before and after training, on the datasets' test frames as rendered.
#[derive(Debug, Clone, Serialize)]
pub struct DistillReport {
    pub steps: Vec<DistillStep>,
    pub validation_before: DistillLosses,
    pub validation_after: DistillLosses,
}

struct Sequence {
    dataset: Dataset,
    cameras: Vec<usize>,
    /// Where the lift samples each camera's features (a BEV teacher only).
    lift: Option<BevSamplingGrid>,
}

/// Timesteps' images of every camera, concatenated, and which sequence each timestep's
/// cameras come from.
struct Batch {
    images: Tensor,
    parts: Vec<(usize, i64)>,
}

impl Sequence {
    /// Frame `frame`'s images of every camera, [V, 3, H, W] in [0, 1].
    fn images(&self, frame: u32, [width, height]: [u32; 2]) -> Result<Tensor> {
        let images = self
            .cameras
            .iter()
            .map(|&c| self.dataset.load_image(frame, c))
            .collect::<Result<Vec<_>>>()?;
        to_model_input(&images, width, height)
    }
}

pub struct Distiller {
    recipe: DistillRecipe,
    teacher: Mcmot,
    student: Mcmot,
    tracker: TrackerConfig,
    sequences: Vec<Sequence>,
}

impl Distiller {
    pub fn new(recipe: DistillRecipe, options: &DistillOptions) -> Result<Self> {
        let teacher_path = &options.teacher;
        let teacher_config = read_config(teacher_path).context("--teacher")?;
        if teacher_config.backbone.kind == recipe.student {
            bail!(
                "field `student`: the teacher's backbone is already {:?}",
                recipe.student
            );
        }
        let mut config = teacher_config.clone();
        config.backbone.kind = recipe.student;
        config.backbone.frozen_batch_norm = false;
        config.name = format!("{}-{}", teacher_config.name, student_name(&recipe));
        config.validate()?;
        tch::manual_seed(recipe.seed as i64);
        let mut student = Mcmot::new(config, options.device)?;
        load_all_but_body(&student, teacher_path)?;
        student.use_channels_last();
        let teacher =
            load_for_inference(teacher_path, options.device, Kind::Float).context("--teacher")?;
        let tracker = read_tracker_config(teacher_path, None).context("--teacher")?;
        let sequences = options
            .data
            .iter()
            .map(|root| {
                let dataset = Dataset::open(root, None)
                    .with_context(|| format!("dataset {}", root.display()))?;
                if dataset.split(Split::Train).is_empty() {
                    bail!("dataset {}: no training frames", root.display());
                }
                let cameras = camera_indices(&dataset, None)?;
                let lift = student
                    .prepare(&scene_geometry(&dataset, &cameras)?)
                    .with_context(|| format!("dataset {}", root.display()))?
                    .bev;
                Ok(Sequence {
                    dataset,
                    cameras,
                    lift,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        if recipe.lift_weight > 0.0 && sequences.iter().any(|s| s.lift.is_none()) {
            bail!("field `lift_weight`: the teacher is a `global` model, which has no lift");
        }
        std::fs::create_dir_all(&options.out)
            .with_context(|| format!("cannot create {}", options.out.display()))?;
        Ok(Self {
            recipe,
            teacher,
            student,
            tracker,
            sequences,
        })
    }

    pub fn student(&self) -> &Mcmot {
        &self.student
    }

    /// Runs the recipe and saves the student's checkpoint with the teacher's tracker config.
    pub fn train(&mut self, options: &DistillOptions) -> Result<DistillReport> {
        let parameters: Vec<(String, Tensor)> = self
            .student
            .var_store()
            .variables()
            .into_iter()
            .filter(|(name, _)| name.starts_with("backbone."))
            .collect();
        let validation_before = self.validation_loss()?;
        let mut optimizer = AdamW::new(self.recipe.optimizer, parameters);
        let mut rng = ChaCha8Rng::seed_from_u64(self.recipe.seed);
        let mut log = StepLog::create(&options.out.join(DISTILL_LOG))?;
        let bar = progress_bar(options.progress, self.recipe.steps, "distilling", "steps");
        let mut steps = Vec::new();
        for step in 1..=self.recipe.steps {
            let start = std::time::Instant::now();
            let batch = self.draw_batch(&mut rng)?;
            let target = tch::no_grad(|| self.teacher.backbone_features(&batch.images, false));
            let features = self.student.backbone_features(&batch.images, true);
            let loss = self.loss(&batch, &features, &target);
            let value = loss.double_value(&[]);
            if !value.is_finite() {
                bail!("step {step}: the loss is {value}");
            }
            optimizer.zero_grad();
            loss.backward();
            optimizer.step();
            let record = DistillStep {
                step,
                loss: value,
                images: batch.images.size()[0],
                seconds: start.elapsed().as_secs_f64(),
            };
            log.write(&record)?;
            bar.set_message(format!("loss {value:.3}"));
            bar.inc(1);
            steps.push(record);
        }
        bar.finish_and_clear();
        let validation_after = self.validation_loss()?;
        save_with_tracker(
            &self.student,
            &self.tracker,
            &options.out.join(STUDENT_CHECKPOINT),
        )?;
        Ok(DistillReport {
            steps,
            validation_before,
            validation_after,
        })
    }

    /// The recipe's loss: the map's share and the lift's, by `lift_weight`.
    fn loss(&self, batch: &Batch, student: &Tensor, teacher: &Tensor) -> Tensor {
        let weight = self.recipe.lift_weight;
        let map = unexplained_variance(student, teacher);
        if weight == 0.0 {
            return map;
        }
        map * (1.0 - weight) + self.lift_loss(batch, student, teacher) * weight
    }

    /// The loss over every camera's lift samples, all timesteps of the batch pooled.
    fn lift_loss(&self, batch: &Batch, student: &Tensor, teacher: &Tensor) -> Tensor {
        let mut samples = (Vec::new(), Vec::new(), Vec::new());
        let mut first = 0;
        for &(sequence, cameras) in &batch.parts {
            let grid = self.sequences[sequence]
                .lift
                .as_ref()
                .expect("a lift loss is refused without a lift");
            // [V, C, Z·rows, columns] → [1, C, 1, V·Z·rows·columns]: grids differ by scene.
            let flat = |t: &Tensor| {
                let c = t.size()[1];
                t.transpose(0, 1).reshape([1, c, 1, -1])
            };
            // The sampler's backward ran far slower here on channels-last features.
            let sample = |t: &Tensor| flat(&grid.sample(&t.narrow(0, first, cameras).contiguous()));
            samples.0.push(sample(student));
            samples.1.push(sample(teacher));
            samples.2.push(flat(&grid.mask));
            first += cameras;
        }
        masked_unexplained_variance(
            &Tensor::cat(&samples.0, 3),
            &Tensor::cat(&samples.1, 3),
            &Tensor::cat(&samples.2, 3),
        )
    }

    /// `frames` timesteps, each of a sequence drawn by its training frames, every camera,
    /// augmented per camera.
    fn draw_batch(&self, rng: &mut ChaCha8Rng) -> Result<Batch> {
        let size = self.student.config().image_size;
        let weights: Vec<usize> = self
            .sequences
            .iter()
            .map(|s| s.dataset.split(Split::Train).len())
            .collect();
        let mut images = Vec::with_capacity(self.recipe.frames);
        let mut parts = Vec::with_capacity(self.recipe.frames);
        for _ in 0..self.recipe.frames {
            let index = pick_by_weight(&weights, rng);
            let sequence = &self.sequences[index];
            let frames = sequence.dataset.split(Split::Train);
            let frame = frames[rng.random_range(0..frames.len())].frame;
            images.push(
                self.recipe
                    .augment
                    .apply(&sequence.images(frame, size)?, rng)?,
            );
            parts.push((index, sequence.cameras.len() as i64));
        }
        Ok(Batch {
            images: Tensor::cat(&images, 0).to_device(self.student.device()),
            parts,
        })
    }

    /// The mean losses over `validation_frames` timesteps of the sequences' test splits,
    /// spread evenly, as rendered (no augmentation, the student's batch norms in eval mode).
    fn validation_loss(&self) -> Result<DistillLosses> {
        let size = self.student.config().image_size;
        let per_sequence = self.recipe.validation_frames.div_ceil(self.sequences.len());
        let mut losses = Vec::new();
        for (index, sequence) in self.sequences.iter().enumerate() {
            let frames = sequence.dataset.split(Split::Test);
            let step = (frames.len() / per_sequence.max(1)).max(1);
            for frame in frames.iter().step_by(step).take(per_sequence) {
                let images = sequence
                    .images(frame.frame, size)?
                    .to_device(self.student.device());
                let batch = Batch {
                    parts: vec![(index, sequence.cameras.len() as i64)],
                    images,
                };
                losses.push(tch::no_grad(|| {
                    let target = self.teacher.backbone_features(&batch.images, false);
                    let features = self.student.backbone_features(&batch.images, false);
                    let map = unexplained_variance(&features, &target).double_value(&[]);
                    let lift = sequence
                        .lift
                        .as_ref()
                        .map(|_| self.lift_loss(&batch, &features, &target).double_value(&[]));
                    (map, lift)
                }));
            }
        }
        if losses.is_empty() {
            bail!("no test frames to validate the student on");
        }
        let n = losses.len() as f64;
        let lift = losses
            .iter()
            .map(|(_, lift)| *lift)
            .sum::<Option<f64>>()
            .map(|sum| sum / n);
        Ok(DistillLosses {
            map: losses.iter().map(|(map, _)| map).sum::<f64>() / n,
            lift,
        })
    }
}

fn student_name(recipe: &DistillRecipe) -> String {
    serde_json::to_value(recipe.student)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| "student".to_string())
}

/// Loads every tensor of the teacher's checkpoint but its backbone's body into the student;
/// anything else missing or misshapen is refused by name.
fn load_all_but_body(student: &Mcmot, teacher: &Path) -> Result<()> {
    let report = load_partial(student, teacher).context("--teacher")?;
    if let Some(m) = report.mismatched.first() {
        bail!(
            "--teacher {}: tensor `{}` has shape {:?}, the student needs {:?}",
            teacher.display(),
            m.name,
            m.found,
            m.expected
        );
    }
    if let Some(name) = report
        .missing
        .iter()
        .chain(&report.unexpected)
        .find(|name| !name.starts_with(BODY))
    {
        bail!(
            "--teacher {}: tensor `{name}` is in only one of teacher and student",
            teacher.display()
        );
    }
    Ok(())
}
