//! The learned appearance's recipe (`mcmot train-appearance`, docs/training.md): the head's
//! size, what a step draws, and the colour augmentation of its crops.
use super::optimizer::OptimizerConfig;
use crate::model::appearance_head::AppearanceConfig;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AppearanceRecipe {
    pub seed: u64,
    pub steps: u64,
    /// Frames a step draws from one sequence; every crop of them joins the loss.
    pub frames: usize,
    /// The frames lie within this many frames of each other: one person's crops are compared
    /// across seconds, as a track's look must hold.
    pub window: usize,
    /// Of the supervised contrastive loss.
    pub temperature: f64,
    /// Standard deviation (metres) of the error added to a person's ground position before
    /// their crops are taken: a detection's cylinder is not exact.
    pub position_jitter: f64,
    /// Likewise, relative, of their height and radius.
    pub size_jitter: f64,
    pub head: AppearanceConfig,
    #[serde(default)]
    pub optimizer: OptimizerConfig,
    #[serde(default)]
    pub augment: CropAugment,
}

/// Colour augmentation per camera and step, as a camera's cast holds over a sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CropAugment {
    /// Range of each channel's gain.
    pub channel_gain: [f64; 2],
    /// Range of the gain of all channels.
    pub brightness: [f64; 2],
    /// Range of the exponent applied to each value.
    pub gamma: [f64; 2],
    /// Standard deviation of the noise added to each value (in [0, 1] units).
    pub noise: f64,
}

impl Default for CropAugment {
    fn default() -> Self {
        Self {
            channel_gain: [1.0, 1.0],
            brightness: [1.0, 1.0],
            gamma: [1.0, 1.0],
            noise: 0.0,
        }
    }
}

impl AppearanceRecipe {
    pub fn read(file: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(file)
            .with_context(|| format!("cannot read appearance recipe {}", file.display()))?;
        let recipe: Self = toml::from_str(&text)
            .with_context(|| format!("invalid appearance recipe {}", file.display()))?;
        recipe
            .validate()
            .with_context(|| format!("appearance recipe {}", file.display()))?;
        Ok(recipe)
    }

    pub fn validate(&self) -> Result<()> {
        for (field, value) in [
            ("steps", self.steps as usize),
            ("frames", self.frames),
            ("window", self.window),
            ("head.dim", self.head.dim as usize),
            ("head.width", self.head.width as usize),
        ] {
            if value == 0 {
                bail!("field `{field}` must be positive");
            }
        }
        if self.window < self.frames {
            bail!(
                "field `window`: {} frames cannot hold `frames` {}",
                self.window,
                self.frames
            );
        }
        if !(self.temperature.is_finite() && self.temperature > 0.0) {
            bail!(
                "field `temperature` must be positive, got {}",
                self.temperature
            );
        }
        for (field, value) in [
            ("position_jitter", self.position_jitter),
            ("size_jitter", self.size_jitter),
            ("augment.noise", self.augment.noise),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                bail!("field `{field}` must be non-negative, got {value}");
            }
        }
        let a = &self.augment;
        for (field, [low, high]) in [
            ("augment.channel_gain", a.channel_gain),
            ("augment.brightness", a.brightness),
            ("augment.gamma", a.gamma),
        ] {
            if !(low.is_finite() && high.is_finite() && 0.0 < low && low <= high) {
                bail!("field `{field}`: must be a range [low, high] with 0 < low <= high");
            }
        }
        Ok(())
    }
}
