//! The distillation recipe (`mcmot distill`, docs/training.md "A cheaper backbone"): which
//! student, how long, and the photometric augmentation both networks see.
use super::augment::AugmentConfig;
use super::optimizer::OptimizerConfig;
use crate::model::config::BackboneKind;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DistillRecipe {
    pub seed: u64,
    pub steps: u64,
    /// Timesteps a step draws, each with all its cameras.
    #[serde(default = "one")]
    pub frames: usize,
    /// The student's backbone; everything after the backbone is the teacher's.
    #[serde(default = "separable")]
    pub student: BackboneKind,
    /// Held-out timesteps (each dataset's test split, evenly spaced) scored at the end.
    #[serde(default = "validation_frames")]
    pub validation_frames: usize,
    /// The loss's share taken at what the lift reads (each camera's features sampled at every
    /// BEV cell and height it sees) rather than over the whole map: 0 is the map alone.
    #[serde(default)]
    pub lift_weight: f64,
    #[serde(default)]
    pub optimizer: OptimizerConfig,
    /// Photometric only: the teacher sees the same augmented images, so the student learns
    /// to answer a colour cast as the teacher does.
    #[serde(default)]
    pub augment: AugmentConfig,
}

fn one() -> usize {
    1
}

fn separable() -> BackboneKind {
    BackboneKind::Separable
}

fn validation_frames() -> usize {
    16
}

impl DistillRecipe {
    pub fn read(file: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(file)
            .with_context(|| format!("cannot read distillation recipe {}", file.display()))?;
        let recipe: Self = toml::from_str(&text)
            .with_context(|| format!("invalid distillation recipe {}", file.display()))?;
        recipe
            .validate()
            .with_context(|| format!("distillation recipe {}", file.display()))?;
        Ok(recipe)
    }

    pub fn validate(&self) -> Result<()> {
        if self.steps == 0 {
            bail!("field `steps` must be positive");
        }
        if self.frames == 0 {
            bail!("field `frames` must be positive");
        }
        if self.validation_frames == 0 {
            bail!("field `validation_frames` must be positive");
        }
        if !(0.0..=1.0).contains(&self.lift_weight) {
            bail!(
                "field `lift_weight` must be in [0, 1], got {}",
                self.lift_weight
            );
        }
        if self.augment.is_geometric() {
            bail!(
                "field `augment`: calibration noise and left-out cameras change what the lift \
                 sees, not the images; distillation takes photometric knobs only"
            );
        }
        self.augment.validate().context("field `augment`")
    }
}
