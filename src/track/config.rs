//! One config per association, each holding exactly the knobs its tracker reads; the
//! checkpoint stores the config with the kind it was tuned for (`stored_config`).
use super::sort::LookConfig;
use super::tracker::QueriesConfig;
use super::{SortConfig, TrackerKind};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// `sort-heatmap`: SORT on the heatmap's peaks, comparing their looks.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SortHeatmapConfig {
    pub sort: SortConfig,
    pub looks: LookConfig,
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
                config.looks.validate()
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
            Self::SortHeatmap(SortHeatmapConfig { sort, looks }) => {
                let mut knobs = sort.knobs_mut();
                knobs.extend(looks.knobs_mut());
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
