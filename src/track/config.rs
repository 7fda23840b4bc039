//! One config per association, each holding exactly the knobs its tracker reads, and the
//! kind that names them; the checkpoint stores the config with the kind it was tuned for
//! (`stored_config`).
pub use super::sort_config::SortConfig;
use super::LearnedConfig;
use crate::model::config::{Architecture, ModelConfig};
use anyhow::{bail, Result};
use clap::ValueEnum;
use serde::{Deserialize, Serialize};

/// Which association turns detections into tracks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrackerKind {
    /// Trackformer's track queries: the model itself follows each track.
    #[default]
    Queries,
    /// SORT: object-query detections, a Kalman filter and Hungarian matching.
    Sort,
    /// SORT on the BEV heatmap's peaks (the dense head alone, no decoder): what the
    /// decoder's queries must beat (`bev` models only).
    #[value(name = "sort-heatmap")]
    #[serde(rename = "sort-heatmap")]
    SortHeatmap,
}

impl TrackerKind {
    /// The kind as the command line and the checkpoint spell it.
    pub fn name(self) -> &'static str {
        match self {
            TrackerKind::Queries => "queries",
            TrackerKind::Sort => "sort",
            TrackerKind::SortHeatmap => "sort-heatmap",
        }
    }

    /// Whether the model's input depends on this association's state (its track queries),
    /// so that the model's outputs cannot be recorded once for many configs.
    pub fn feeds_back(self) -> bool {
        self == TrackerKind::Queries
    }

    /// Whether this association can track with a model of `config`, checked before any
    /// frame is run.
    pub fn check_model(self, config: &ModelConfig) -> Result<()> {
        if self == TrackerKind::SortHeatmap && config.architecture != Architecture::Bev {
            bail!(
                "the sort-heatmap tracker needs a `bev` model (heatmap proposals), and {} is `{:?}`",
                config.name,
                config.architecture
            );
        }
        Ok(())
    }
}

/// Trackformer's knobs: when a track query keeps, loses or regains its track, and when an
/// object query starts one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QueriesConfig {
    /// An active track stays active while its score is above this.
    pub track_thresh: f64,
    /// An object query above this starts a new track.
    pub det_thresh: f64,
    /// An inactive track whose score passes this is revived under its old id.
    pub reid_thresh: f64,
    /// Steps an inactive track is kept before it is dropped.
    pub inactive_patience: u32,
    /// A new detection closer than this (metres) to a kept track is a duplicate.
    pub nms_dist: f64,
}

impl Default for QueriesConfig {
    fn default() -> Self {
        Self {
            track_thresh: 0.4,
            det_thresh: 0.5,
            reid_thresh: 0.4,
            inactive_patience: 5,
            nms_dist: 0.3,
        }
    }
}

impl QueriesConfig {
    pub fn validate(&self) -> Result<()> {
        for (field, value) in [
            ("track_thresh", self.track_thresh),
            ("det_thresh", self.det_thresh),
            ("reid_thresh", self.reid_thresh),
        ] {
            check_probability(field, value)?;
        }
        check_distance("nms_dist", self.nms_dist)
    }

    pub fn knobs_mut(&mut self) -> Vec<(&'static str, Knob<'_>)> {
        vec![
            ("det_thresh", Knob::Number(&mut self.det_thresh)),
            ("track_thresh", Knob::Number(&mut self.track_thresh)),
            ("reid_thresh", Knob::Number(&mut self.reid_thresh)),
            (
                "inactive_patience",
                Knob::Count(&mut self.inactive_patience),
            ),
            ("nms_dist", Knob::Number(&mut self.nms_dist)),
        ]
    }
}

/// A threshold on p(person).
pub(super) fn check_probability(field: &str, value: f64) -> Result<()> {
    if !(0.0..=1.0).contains(&value) {
        bail!("tracker field `{field}`: must be in [0, 1], got {value}");
    }
    Ok(())
}

/// A non-negative distance in metres.
pub(super) fn check_distance(field: &str, value: f64) -> Result<()> {
    if !(value.is_finite() && value >= 0.0) {
        bail!("tracker field `{field}`: must be a non-negative distance in metres, got {value}");
    }
    Ok(())
}

/// How SORT uses detections' looks (`sort-heatmap`), as DeepSORT uses its appearance
/// embeddings: in the association cost, as a gate, and to re-identify lost tracks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LookConfig {
    /// Metres of cost per unit of colour distance between a track's look and a detection's
    /// (0: position alone decides).
    pub look_weight: f64,
    /// Largest colour distance that may be associated (colour distances never exceed
    /// √6 ≈ 2.45, so 2.5 never binds).
    pub look_gate: f64,
    /// Steps after its last detection during which an unseen track may be re-identified by
    /// its look, wherever it went (0: never; only tracks and detections with looks).
    pub reid_patience: u32,
    /// Largest colour distance at which a track is re-identified: tighter than `look_gate`,
    /// since position no longer narrows the choice.
    pub reid_gate: f64,
    /// The fastest a person is taken to walk, m/s: how far from where a track was last seen
    /// it may be re-identified.
    pub reid_speed: f64,
}

impl Default for LookConfig {
    fn default() -> Self {
        Self {
            look_weight: 0.0,
            look_gate: 2.5,
            reid_patience: 0,
            reid_gate: 0.15,
            reid_speed: 2.0,
        }
    }
}

impl LookConfig {
    /// Whether any knob reads the looks: a weight, re-identification, or a gate under the
    /// largest colour distance √6.
    pub fn is_active(&self) -> bool {
        self.look_weight > 0.0 || self.reid_patience > 0 || self.look_gate < 6f64.sqrt()
    }

    pub fn validate(&self) -> Result<()> {
        if !(self.look_weight.is_finite() && self.look_weight >= 0.0) {
            bail!("tracker field `look_weight`: must be a non-negative cost in metres");
        }
        for (field, value) in [("look_gate", self.look_gate), ("reid_gate", self.reid_gate)] {
            if !(value.is_finite() && value > 0.0) {
                bail!("tracker field `{field}`: must be a positive colour distance");
            }
        }
        if !(self.reid_speed.is_finite() && self.reid_speed > 0.0) {
            bail!("tracker field `reid_speed`: must be a positive speed in m/s");
        }
        Ok(())
    }

    pub fn knobs_mut(&mut self) -> Vec<(&'static str, Knob<'_>)> {
        vec![
            ("look_weight", Knob::Number(&mut self.look_weight)),
            ("look_gate", Knob::Number(&mut self.look_gate)),
            ("reid_patience", Knob::Count(&mut self.reid_patience)),
            ("reid_gate", Knob::Number(&mut self.reid_gate)),
            ("reid_speed", Knob::Number(&mut self.reid_speed)),
        ]
    }
}

/// `sort-heatmap`: SORT on the heatmap's peaks, comparing their looks.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SortHeatmapConfig {
    pub sort: SortConfig,
    /// The hand-made colour looks: off by default, the learned heads replace them.
    pub looks: LookConfig,
    /// The model's motion and re-identification heads.
    pub learned: LearnedConfig,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum TrackerConfig {
    Queries(QueriesConfig),
    Sort(SortConfig),
    #[serde(rename = "sort-heatmap")]
    SortHeatmap(SortHeatmapConfig),
}

impl TrackerConfig {
    /// The defaults of docs/design.md §9 for `kind`.
    pub fn default_for(kind: TrackerKind) -> Self {
        match kind {
            TrackerKind::Queries => Self::Queries(QueriesConfig::default()),
            TrackerKind::Sort => Self::Sort(SortConfig::default()),
            TrackerKind::SortHeatmap => Self::SortHeatmap(SortHeatmapConfig::default()),
        }
    }

    /// Seconds a timestep stands for when the client sends no timestamps: a timestamp's
    /// interval counts as that many steps (`track::Elapsed`). The queries tracker has no
    /// motion model of its own and counts in SORT's default steps.
    pub fn dt(&self) -> f64 {
        match self {
            Self::Queries(_) => SortConfig::default().dt,
            Self::Sort(config) => config.dt,
            Self::SortHeatmap(config) => config.sort.dt,
        }
    }

    pub fn kind(&self) -> TrackerKind {
        match self {
            Self::Queries(_) => TrackerKind::Queries,
            Self::Sort(_) => TrackerKind::Sort,
            Self::SortHeatmap(_) => TrackerKind::SortHeatmap,
        }
    }

    pub fn validate(&self) -> Result<()> {
        match self {
            Self::Queries(config) => config.validate(),
            Self::Sort(config) => config.validate(),
            Self::SortHeatmap(config) => {
                config.sort.validate()?;
                config.looks.validate()?;
                config.learned.validate()
            }
        }
    }

    /// This config's detection threshold: every kind has one.
    pub fn det_thresh(&self) -> f64 {
        match self {
            Self::Queries(config) => config.det_thresh,
            Self::Sort(config) => config.det_thresh,
            Self::SortHeatmap(config) => config.sort.det_thresh,
        }
    }

    /// This config with the given thresholds replaced (from a command line or a serve
    /// config), validated. A threshold the kind has no use for is an error, not ignored.
    pub fn with_overrides(
        mut self,
        det_thresh: Option<f64>,
        track_thresh: Option<f64>,
        reid_thresh: Option<f64>,
    ) -> Result<Self> {
        for (name, value) in [
            ("det_thresh", det_thresh),
            ("track_thresh", track_thresh),
            ("reid_thresh", reid_thresh),
        ] {
            if let Some(value) = value {
                self.set_knob(name, value)?;
            }
        }
        self.validate()?;
        Ok(self)
    }

    /// Every knob of this kind, by the name the checkpoint, `tune` and overrides use.
    pub fn knobs_mut(&mut self) -> Vec<(&'static str, Knob<'_>)> {
        match self {
            Self::Queries(config) => config.knobs_mut(),
            Self::Sort(config) => config.knobs_mut(),
            Self::SortHeatmap(SortHeatmapConfig {
                sort,
                looks,
                learned,
            }) => {
                let mut knobs = sort.knobs_mut();
                knobs.extend(looks.knobs_mut());
                knobs.extend(learned.knobs_mut());
                knobs
            }
        }
    }

    /// The knob `name`'s value; `None` if this kind has no such knob.
    pub fn knob(&self, name: &str) -> Option<f64> {
        let mut config = *self;
        let value = config
            .knobs_mut()
            .into_iter()
            .find(|(knob, _)| *knob == name)
            .map(|(_, knob)| knob.value());
        value
    }

    /// Sets the knob `name` (not validated: `validate` judges the whole config). A knob this
    /// kind lacks, or a fraction for a count, is an error naming it.
    pub fn set_knob(&mut self, name: &str, value: f64) -> Result<()> {
        let kind = self.kind();
        let mut knobs = self.knobs_mut();
        let names: Vec<&str> = knobs.iter().map(|(knob, _)| *knob).collect();
        let Some(at) = names.iter().position(|knob| *knob == name) else {
            bail!(
                "tracker field `{name}`: the {} tracker has no such knob (it has {})",
                kind.name(),
                names.join(", ")
            );
        };
        knobs.swap_remove(at).1.set(name, value)
    }
}

/// One knob of a config, to read or set by name.
pub enum Knob<'a> {
    Number(&'a mut f64),
    Count(&'a mut u32),
}

impl Knob<'_> {
    pub fn value(&self) -> f64 {
        match self {
            Knob::Number(value) => **value,
            Knob::Count(value) => f64::from(**value),
        }
    }

    fn set(self, name: &str, value: f64) -> Result<()> {
        match self {
            Knob::Number(knob) => *knob = value,
            Knob::Count(knob) => {
                if !(value.fract() == 0.0 && (0.0..=f64::from(u32::MAX)).contains(&value)) {
                    bail!("tracker field `{name}`: must be a whole number of steps, got {value}");
                }
                *knob = value as u32;
            }
        }
        Ok(())
    }
}
