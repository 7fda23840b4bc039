//! The training loop (docs/design.md §8): sample a timestep (and, for track queries, a clip of
//! earlier ones), run the model, the three-part matching and the set + dense losses,
//! accumulate over a batch, step AdamW; validate by tracking the validation frames and scoring
//! them; keep the latest and the best checkpoint and everything needed to resume.
use super::config::{TrackQueryConfig, TrainConfig};
use super::criterion::{dense_loss, dense_targets, layer_loss, LossTerms};
use super::curves::{plot_curves, CURVES_FILE};
use super::init_checkpoint::{keep_appearance, load_init};
use super::optimizer::AdamW;
use super::run_log::progress_bar;
use super::track_queries::{assign_targets, sample_track_queries, SampledTracks};
use super::training_set::TrainingSet;
use crate::dataset::Split;
use crate::eval::dataset_eval::{BevTruth, MAIN_BEV_THRESHOLD};
use crate::model::bev::BevGrid;
use crate::model::checkpoint::{load_exact, read_tensors, write_tensors};
use crate::model::mcmot::{Mcmot, ModelOutput};
use crate::track::offline::OfflineRun;
use crate::track::stored_config::save_with_tracker;
use crate::track::threshold_search::best_config;
use crate::track::TrackerConfig;
use anyhow::{bail, Context, Result};
use indicatif::ProgressBar;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::{Path, PathBuf};
use tch::{Device, Kind, Tensor};

pub const LATEST: &str = "latest.safetensors";
pub const BEST: &str = "best.safetensors";
const OPTIMIZER_STATE: &str = "optimizer.safetensors";
const RUN_STATE: &str = "state.json";
pub const LOG: &str = "log.jsonl";

pub struct TrainOptions {
    /// The dataset that trains and validates.
    pub data: PathBuf,
    pub scene: Option<PathBuf>,
    /// More datasets whose training frames join `data`'s, each with its own rig and area.
    pub extra_data: Vec<PathBuf>,
    pub out: PathBuf,
    pub resume: bool,
    /// Stop after this many steps (a partial run that `resume` continues).
    pub stop_at: Option<u64>,
    /// Cameras to train on (ids); all when `None`.
    pub cameras: Option<Vec<String>>,
    pub progress: bool,
    /// Where the model and its inputs live (`DeviceSpec::resolve`).
    pub device: Device,
}

/// What survives a stop: where the run is and the best validation so far.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
struct RunState {
    step: u64,
    best_idf1: f64,
    tracker: TrackerConfig,
}

#[derive(Debug, Clone, Serialize)]
pub struct Validation {
    pub step: u64,
    pub idf1: f64,
    pub mota: f64,
    pub det_thresh: f64,
}

pub struct Trainer {
    config: TrainConfig,
    /// The first set validates; every set's training frames are drawn from, uniformly.
    sets: Vec<TrainingSet>,
    model: Mcmot,
    out: PathBuf,
}

impl Trainer {
    pub fn new(config: TrainConfig, options: &TrainOptions) -> Result<Self> {
        let mut model_config = config.model_config()?;
        if let Some(init) = config.init_checkpoint() {
            keep_appearance(&mut model_config, &init).context("training config field `init`")?;
        }
        config
            .validation_tracker
            .check_model(&model_config)
            .context("training config field `validation_tracker`")?;
        tch::manual_seed(config.seed as i64);
        let mut model = Mcmot::new(model_config, options.device)?;
        if let Some(init) = config.init_checkpoint() {
            load_init(&model, &init).context("training config field `init`")?;
        }
        // oneDNN's convolution backward runs fastest channels-last too (docs/experiments.md).
        model.use_channels_last();
        let first = TrainingSet::open(
            &model,
            &options.data,
            options.scene.as_deref(),
            options.cameras.as_deref(),
        )?;
        if first.dataset.split(config.validation_split).is_empty() {
            bail!(
                "dataset {}: the {:?} split validation uses has no frames",
                first.dataset.root.display(),
                config.validation_split
            );
        }
        let mut sets = vec![first];
        for data in &options.extra_data {
            let set = TrainingSet::open(&model, data, None, None)
                .with_context(|| format!("--extra-data {}", data.display()))?;
            sets.push(set);
        }
        std::fs::create_dir_all(&options.out)
            .with_context(|| format!("cannot create {}", options.out.display()))?;
        Ok(Self {
            config,
            sets,
            model,
            out: options.out.clone(),
        })
    }

    pub fn model(&self) -> &Mcmot {
        &self.model
    }

    /// The loss of one timestep of set `s`, with track queries from earlier frames when
    /// sampled (a clip, `track_queries.clip_frames` long at most): the mean over the clip's
    /// trained frames.
    fn sample_loss(&mut self, s: usize, index: usize, rng: &mut ChaCha8Rng) -> Result<LossTerms> {
        let set = &mut self.sets[s];
        let sample_cameras = set.draw_sample_cameras(&self.model, &self.config.augment, rng)?;
        let tq = self.config.track_queries.clone();
        let clip = clip_indices(index, &tq, rng);
        let frames: Vec<_> = clip
            .iter()
            .map(|&at| set.train_frames()[at].clone())
            .collect();
        let clip_images = frames
            .iter()
            .map(|frame| set.frame_images(&self.model, frame.frame))
            .collect::<Result<Vec<_>>>()?;
        let cameras = match &sample_cameras {
            Some(s) => s.indices.clone(),
            None => set.cameras.clone(),
        };
        let clip_targets: Vec<_> = frames
            .iter()
            .map(|frame| set.targets(frame, &cameras))
            .collect();
        let (cache, seen) = match &sample_cameras {
            Some(s) => (&s.cache, Some(&s.positions)),
            None => (&set.cache, None),
        };
        let mut tracks = SampledTracks::none(self.model.config().d_model, self.model.device());
        let mut total: Option<LossTerms> = None;
        for (k, (images, targets)) in clip_images.into_iter().zip(clip_targets).enumerate() {
            let images = match seen {
                Some(positions) => images.index_select(0, positions),
                None => images,
            };
            let images = self.config.augment.apply(&images, rng)?;
            let last = k + 1 == frames.len();
            let output = if last || tq.clip_gradient {
                let output = self.model.forward(&images, cache, &tracks.queries, true)?;
                let terms = frame_loss(
                    &output,
                    &tracks.ids,
                    &targets,
                    set.grid.as_ref(),
                    &self.config,
                )?;
                total = Some(match total {
                    Some(sum) => sum.plus(&terms),
                    None => terms,
                });
                output
            } else {
                tch::no_grad(|| self.model.forward(&images, cache, &tracks.queries, false))?
            };
            if !last {
                tracks = sample_track_queries(&output, &targets, &self.config.matcher, &tq, rng)?;
            }
        }
        let trained = if tq.clip_gradient { frames.len() } else { 1 };
        Ok(total
            .expect("a clip trains its last frame")
            .scaled(1.0 / trained as f64))
    }

    /// Tracks the validation frames with the recipe's validation tracker and scores them in
    /// BEV at 1 m against `truth`, the targets of the validation split.
    pub fn validate(&self, tracker: TrackerConfig, truth: &BevTruth) -> Result<(f64, f64)> {
        let rows = OfflineRun {
            model: &self.model,
            dataset: &self.sets[0].dataset,
            split: truth.split(),
            cameras: self.sets[0].cameras.clone(),
            config: tracker,
            frame_seconds: None,
            progress: false,
        }
        .run()?;
        let metrics = truth.score(&rows, MAIN_BEV_THRESHOLD)?.metrics();
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        Ok((finite(metrics.idf1), finite(metrics.mota)))
    }

    fn validation_split(&self) -> Split {
        self.config.validation_split
    }

    fn save_state(&self, optimizer: &AdamW, state: &RunState) -> Result<()> {
        save_with_tracker(&self.model, &state.tracker, &self.out.join(LATEST))?;
        write_tensors(
            &self.out.join(OPTIMIZER_STATE),
            &optimizer.state_tensors(),
            HashMap::new(),
        )?;
        std::fs::write(
            self.out.join(RUN_STATE),
            serde_json::to_string_pretty(state)?,
        )?;
        Ok(())
    }

    fn restore(&self, optimizer: &mut AdamW) -> Result<RunState> {
        let state_file = self.out.join(RUN_STATE);
        let text = std::fs::read_to_string(&state_file).with_context(|| {
            format!(
                "--resume: no run to resume in {} ({RUN_STATE} missing)",
                self.out.display()
            )
        })?;
        let state: RunState = serde_json::from_str(&text)
            .with_context(|| format!("{}: malformed", state_file.display()))?;
        load_exact(&self.model, &self.out.join(LATEST)).context("--resume")?;
        let (tensors, _) = read_tensors(&self.out.join(OPTIMIZER_STATE))?;
        optimizer.load_state(&tensors, state.step)?;
        Ok(state)
    }

    /// Runs (or resumes) the recipe; returns every validation.
    pub fn train(&mut self, options: &TrainOptions) -> Result<Vec<Validation>> {
        let parameters: Vec<(String, Tensor)> =
            self.model.var_store().variables().into_iter().collect();
        let mut optimizer = AdamW::new(self.config.optimizer, parameters);
        let mut state = RunState {
            step: 0,
            best_idf1: -1.0,
            tracker: self.config.tracker(),
        };
        if options.resume {
            state = self.restore(&mut optimizer)?;
        }
        let end = options
            .stop_at
            .unwrap_or(self.config.steps)
            .min(self.config.steps);
        let frames = self.training_frames();
        let mut log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.out.join(LOG))?;
        let bar = progress_bar(options.progress, self.config.steps, "training", "steps");
        bar.set_position(state.step);
        let mut validations = Vec::new();
        let started = std::time::Instant::now();
        while state.step < end {
            let batch = self.train_step(state.step, &frames, &mut optimizer)?;
            state.step += 1;
            let record = serde_json::json!({
                "step": state.step, "losses": batch.losses, "lr": batch.learning_rates,
                "grad_norm": batch.grad_norm, "elapsed_s": started.elapsed().as_secs_f64(),
                "sets": batch.sets,
            });
            writeln!(log, "{record}")?;
            bar.set_message(format!("loss {:.3}", batch.losses["loss"]));
            bar.inc(1);
            if self.validates_at(state.step) {
                let validation = self.validate_step(&mut state, &mut log, &bar)?;
                validations.push(validation);
                self.save_state(&optimizer, &state)?;
            }
        }
        if !self.validates_at(state.step) {
            self.save_state(&optimizer, &state)?;
        }
        bar.finish_and_clear();
        Ok(validations)
    }

    /// Every training frame of every set, as (set, index in its training split).
    fn training_frames(&self) -> Vec<(usize, usize)> {
        self.sets
            .iter()
            .enumerate()
            .flat_map(|(s, set)| (0..set.train_frames().len()).map(move |i| (s, i)))
            .collect()
    }

    /// Validate (and save the state) after `step`? Each `validate_every`th, and the last.
    fn validates_at(&self, step: u64) -> bool {
        step.is_multiple_of(self.config.validate_every) || step == self.config.steps
    }

    /// Optimizer step `step`: a batch of timesteps drawn from `frames`, their losses'
    /// gradients accumulated, one AdamW step.
    fn train_step(
        &mut self,
        step: u64,
        frames: &[(usize, usize)],
        optimizer: &mut AdamW,
    ) -> Result<BatchStep> {
        // Seeded per step, so a resumed run draws exactly what an uninterrupted one would.
        tch::manual_seed((self.config.seed.wrapping_mul(1_000_003) ^ step) as i64);
        let mut rng =
            ChaCha8Rng::seed_from_u64(self.config.seed ^ step.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        optimizer.zero_grad();
        let mut losses: HashMap<&'static str, f64> = HashMap::new();
        let mut sets = Vec::new();
        for _ in 0..self.config.batch {
            let (set, index) = frames[rng.random_range(0..frames.len())];
            sets.push(set);
            let terms = self.sample_loss(set, index, &mut rng)?;
            let total = terms.total(&self.config.loss) / self.config.batch as f64;
            total.backward();
            *losses.entry("loss").or_default() += total.double_value(&[]);
            for (name, value) in terms.values() {
                *losses.entry(name).or_default() += value / self.config.batch as f64;
            }
        }
        let learning_rates = optimizer.learning_rates();
        let grad_norm = optimizer.step();
        Ok(BatchStep {
            losses,
            learning_rates,
            grad_norm,
            sets,
        })
    }

    /// Validates the model at `state`'s step, logs and plots it, and keeps the model as the
    /// best checkpoint when it beats the best so far.
    fn validate_step(
        &self,
        state: &mut RunState,
        log: &mut std::fs::File,
        bar: &ProgressBar,
    ) -> Result<Validation> {
        let truth = BevTruth::new(&self.sets[0].dataset, self.validation_split());
        let (idf1, mota) = self.validate(state.tracker, &truth)?;
        let validation = Validation {
            step: state.step,
            idf1,
            mota,
            det_thresh: state.tracker.det_thresh(),
        };
        writeln!(log, "{}", serde_json::json!({ "validation": validation }))?;
        log.flush()?;
        plot_curves(&self.out.join(LOG), &self.out.join(CURVES_FILE))?;
        bar.println(format!(
            "step {}: validation IDF1 {idf1:.3} MOTA {mota:.3}",
            state.step
        ));
        if idf1 > state.best_idf1 {
            state.best_idf1 = idf1;
            save_with_tracker(&self.model, &state.tracker, &self.out.join(BEST))?;
        }
        Ok(validation)
    }

    /// Loads the checkpoint at `path` (the best one), chooses `det_thresh` for it on the
    /// validation frames (docs/design.md §7: early in training every query may fire at 0.5) and
    /// stores that in the checkpoint.
    pub fn choose_det_thresh(&self, path: &Path) -> Result<TrackerConfig> {
        load_exact(&self.model, path)?;
        let truth = BevTruth::new(&self.sets[0].dataset, self.validation_split());
        let base = self.config.tracker();
        let candidates = self
            .config
            .det_thresh_candidates
            .iter()
            .map(|&det_thresh| base.with_overrides(Some(det_thresh), None, None))
            .collect::<Result<Vec<_>>>()
            .context("training config field `det_thresh_candidates`")?;
        let chosen = best_config(candidates, |tracker| self.validate(tracker, &truth))?
            .map_or(base, |best| best.config);
        save_with_tracker(&self.model, &chosen, path)?;
        Ok(chosen)
    }
}

/// What one optimizer step did, for the log.
struct BatchStep {
    /// Each loss term's mean over the batch, and their weighted total as `loss`.
    losses: HashMap<&'static str, f64>,
    /// The learning rate of each parameter group this step.
    learning_rates: BTreeMap<&'static str, f64>,
    grad_norm: f64,
    /// The set each of the batch's timesteps was drawn from.
    sets: Vec<usize>,
}

/// The run's progress bar, hidden unless `progress`.
/// A clip's frame indices in the training split, oldest first, ending at `index`: with
/// probability `track_queries.probability` up to `clip_frames - 1` earlier frames, each
/// 1..=`max_frame_gap` before the next.
fn clip_indices(index: usize, tq: &TrackQueryConfig, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let mut clip = vec![index];
    if index > 0 && rng.random::<f64>() < tq.probability {
        while clip.len() < tq.clip_frames && clip[0] > 0 {
            let at = clip[0];
            let gap = rng.random_range(1..=tq.max_frame_gap.min(at).max(1));
            clip.insert(0, at - gap);
        }
    }
    clip
}

/// The loss of one frame's output against its targets: the set criterion per decoder layer
/// (track queries first, with the identities `track_ids` they carry) and the dense terms.
fn frame_loss(
    output: &ModelOutput,
    track_ids: &[Option<i64>],
    targets: &[(i64, [f64; 4])],
    grid: Option<&BevGrid>,
    config: &TrainConfig,
) -> Result<LossTerms> {
    let device = output.embeddings.device();
    let target_rows: Vec<f32> = targets.iter().flat_map(|t| t.1.map(|v| v as f32)).collect();
    let target_tensor = Tensor::from_slice(&target_rows)
        .view([targets.len() as i64, 4])
        .to_device(device);
    let num_objects = (targets.len() as f64).max(1.0);
    let zero = || Tensor::zeros([], (Kind::Float, device));
    let (mut ce, mut l1) = (zero(), zero());
    for layer in &output.layers {
        let assignment = assign_targets(layer, track_ids, targets, &config.matcher)?;
        let (c, l) = layer_loss(
            layer,
            &assignment,
            track_ids.len(),
            &target_tensor,
            &config.loss,
            num_objects,
        );
        ce += c;
        l1 += l;
    }
    let (heatmap, offset, size) = match (&output.dense, grid) {
        (Some(maps), Some(grid)) => {
            let cylinders: Vec<[f64; 4]> = targets.iter().map(|t| t.1).collect();
            dense_loss(
                maps,
                &dense_targets(grid, &cylinders, config.loss.heatmap_sigma),
            )
        }
        _ => (zero(), zero(), zero()),
    };
    Ok(LossTerms {
        ce,
        l1,
        heatmap,
        offset,
        size,
    })
}
