//! A training recipe (`configs/train/*.toml`): which model, the optimizer, the losses, the
//! track-query sampling and how often to validate.
use super::augment::AugmentConfig;
use super::criterion::LossWeights;
use super::matcher::MatcherWeights;
use super::optimizer::OptimizerConfig;
use crate::dataset::Split;
use crate::model::config::ModelConfig;
use crate::track::{TrackerConfig, TrackerKind};
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackQueryConfig {
    /// Share of samples trained with track queries from a previous frame.
    pub probability: f64,
    /// The previous frame is 1..=`max_frame_gap` frames back.
    pub max_frame_gap: usize,
    /// Chance to drop each matched track query (a false negative to recover from).
    pub false_negative: f64,
    /// Chance per kept track query to add an unmatched output as a false-positive track query.
    pub false_positive: f64,
    /// Frames of a clip when track queries are sampled: the oldest detects, each later one
    /// gets the track queries of the one before (2: Trackformer's pair).
    pub clip_frames: usize,
    /// Train every frame of a clip, with the gradient flowing through the track queries into
    /// the earlier frames (MOTR's clips); otherwise only the last frame is trained and the
    /// earlier ones run without gradient (Trackformer).
    pub clip_gradient: bool,
}

/// The longest clip a config may ask for: each frame is a whole forward and backward.
pub const MAX_CLIP_FRAMES: usize = 8;

impl Default for TrackQueryConfig {
    fn default() -> Self {
        Self {
            probability: 0.8,
            max_frame_gap: 5,
            false_negative: 0.1,
            false_positive: 0.1,
            clip_frames: 2,
            clip_gradient: false,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Model config, relative to this file.
    pub model: PathBuf,
    /// Optimizer steps.
    pub steps: u64,
    /// Timesteps per optimizer step (gradient accumulation).
    #[serde(default = "default_batch")]
    pub batch: u64,
    #[serde(default)]
    pub seed: u64,
    /// Validate (track the validation frames, score IDF1) every this many steps.
    #[serde(default = "default_validate_every")]
    pub validate_every: u64,
    /// Candidate detection thresholds tried at the end on validation data.
    #[serde(default = "default_det_thresholds")]
    pub det_thresh_candidates: Vec<f64>,
    /// Frames validation tracks: the dataset's held-back test split, or the training frames
    /// (for overfitting a tiny scene).
    #[serde(default = "default_validation_split")]
    pub validation_split: Split,
    #[serde(default)]
    pub optimizer: OptimizerConfig,
    #[serde(default)]
    pub loss: LossWeights,
    #[serde(default)]
    pub matcher: MatcherWeights,
    #[serde(default)]
    pub track_queries: TrackQueryConfig,
    /// Per-camera image augmentation of every training sample (off by default).
    #[serde(default)]
    pub augment: AugmentConfig,
    /// The tracker config validation tracks with (its `kind` must be `validation_tracker`);
    /// docs/design.md §9's defaults for that kind if absent.
    #[serde(default)]
    pub tracker: Option<TrackerConfig>,
    /// The association validation tracks with: pick the best checkpoint by the tracker that
    /// will serve it.
    #[serde(default)]
    pub validation_tracker: TrackerKind,
    /// Checkpoint whose weights the run starts from (fine-tuning), relative to this file; the
    /// optimizer starts fresh.
    #[serde(default)]
    pub init: Option<PathBuf>,
    #[serde(skip)]
    pub source: Option<PathBuf>,
}

fn default_validation_split() -> Split {
    Split::Test
}

fn default_batch() -> u64 {
    4
}

fn default_validate_every() -> u64 {
    500
}

fn default_det_thresholds() -> Vec<f64> {
    vec![0.3, 0.4, 0.5, 0.6, 0.7]
}

impl TrainConfig {
    pub fn read(file: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(file)
            .with_context(|| format!("cannot read training config {}", file.display()))?;
        let mut config: TrainConfig = toml::from_str(&text)
            .with_context(|| format!("invalid training config {}", file.display()))?;
        config.source = Some(file.to_path_buf());
        if config.steps == 0 || config.batch == 0 || config.validate_every == 0 {
            bail!(
                "{}: fields `steps`, `batch` and `validate_every` must be positive",
                file.display()
            );
        }
        let clip_frames = config.track_queries.clip_frames;
        if !(2..=MAX_CLIP_FRAMES).contains(&clip_frames) {
            bail!(
                "{}: field `track_queries.clip_frames`: must be in 2..={MAX_CLIP_FRAMES}, got \
                 {clip_frames}",
                file.display()
            );
        }
        if let Some(tracker) = &config.tracker {
            if tracker.kind() != config.validation_tracker {
                bail!(
                    "{}: field `tracker`: its kind `{}` is not `validation_tracker` (`{}`)",
                    file.display(),
                    tracker.kind().name(),
                    config.validation_tracker.name()
                );
            }
            tracker
                .validate()
                .with_context(|| file.display().to_string())?;
        }
        config
            .augment
            .validate()
            .with_context(|| format!("training config {}", file.display()))?;
        Ok(config)
    }

    /// The tracker config validation starts from.
    pub fn tracker(&self) -> TrackerConfig {
        self.tracker
            .unwrap_or(TrackerConfig::default_for(self.validation_tracker))
    }

    /// A path the recipe names, relative to the recipe file.
    fn resolve(&self, path: &Path) -> PathBuf {
        let base = self
            .source
            .as_ref()
            .and_then(|s| s.parent())
            .unwrap_or(Path::new("."));
        base.join(path)
    }

    /// The checkpoint to start from, if the recipe names one.
    pub fn init_checkpoint(&self) -> Option<PathBuf> {
        self.init.as_deref().map(|p| self.resolve(p))
    }

    pub fn model_config(&self) -> Result<ModelConfig> {
        let path = self.resolve(&self.model);
        ModelConfig::from_file(&path).with_context(|| {
            format!(
                "training config field `model`: cannot use {}",
                path.display()
            )
        })
    }
}
