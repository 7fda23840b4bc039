//! A recipe for the association heads (`configs/train/association.toml`): trained on the
//! feature cache of a frozen checkpoint, which `mcmot cache-features` renders with this
//! recipe's augmentation (docs/training.md).
use super::augment::AugmentConfig;
use super::optimizer::OptimizerConfig;
use crate::model::config::AssociationConfig;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeadsConfig {
    pub steps: u64,
    /// Clips (a step, an earlier one of the same render, the earlier one in another
    /// render) per optimizer step.
    pub batch: u64,
    #[serde(default)]
    pub seed: u64,
    /// Renders `cache-features` writes of every frame (render 0 unaugmented).
    pub renders: u64,
    /// The heads' sizes; `max_gap` is also the longest gap a clip spans.
    pub heads: AssociationConfig,
    /// Temperature of the contrastive term over embeddings.
    pub temperature: f64,
    /// Scale of the cosine classifier over the training identities.
    pub id_scale: f64,
    /// Weights of the loss terms.
    pub motion_weight: f64,
    pub contrastive_weight: f64,
    pub id_weight: f64,
    /// Also train the BEV encoder and dense head with their heatmap losses (otherwise they
    /// stay frozen with the backbone, and detection is exactly the checkpoint's).
    #[serde(default)]
    pub train_detection: bool,
    #[serde(default)]
    pub optimizer: OptimizerConfig,
    /// The augmentation of renders 1 and up.
    #[serde(default)]
    pub augment: AugmentConfig,
}

impl HeadsConfig {
    pub fn read(file: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(file)
            .with_context(|| format!("cannot read heads config {}", file.display()))?;
        let config: HeadsConfig = toml::from_str(&text)
            .with_context(|| format!("invalid heads config {}", file.display()))?;
        for (field, value) in [
            ("steps", config.steps),
            ("batch", config.batch),
            ("renders", config.renders),
        ] {
            if value == 0 {
                bail!("{}: field `{field}` must be positive", file.display());
            }
        }
        for (field, value) in [
            ("temperature", config.temperature),
            ("id_scale", config.id_scale),
        ] {
            if !(value.is_finite() && value > 0.0) {
                bail!(
                    "{}: field `{field}` must be positive, got {value}",
                    file.display()
                );
            }
        }
        config
            .augment
            .validate()
            .with_context(|| format!("heads config {}", file.display()))?;
        Ok(config)
    }
}
