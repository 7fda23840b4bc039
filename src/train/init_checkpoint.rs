//! What a training run takes from the checkpoint it starts from (`init`, `--init`): every
//! tensor of the recipe's model, less the association heads of a detector being retrained,
//! plus an appearance head the recipe's model lacks.
use super::heads_trainer::is_association_parameter;
use crate::model::checkpoint::{load_partial, read_config};
use crate::model::config::ModelConfig;
use crate::model::mcmot::Mcmot;
use anyhow::{bail, Result};
use std::path::Path;

/// The init checkpoint's appearance head, where the recipe's model has none: it reads the
/// images at each detection's cylinder, not the detector's features, so a retrained detector
/// keeps it (the losses here never reach it, so it stays as it is).
pub fn keep_appearance(model: &mut ModelConfig, init: &Path) -> Result<()> {
    if model.appearance.is_none() {
        model.appearance = read_config(init)?.appearance;
    }
    Ok(())
}

/// Loads the checkpoint a run starts from, every tensor of the model; its association heads
/// are left out when the recipe's model has none: they read the detector being retrained,
/// so they are retrained on its own feature cache afterwards (`mcmot train-heads`).
pub fn load_init(model: &Mcmot, init: &Path) -> Result<()> {
    let report = load_partial(model, init)?;
    let foreign = report
        .unexpected
        .iter()
        .any(|name| !is_association_parameter(name));
    if foreign || !report.missing.is_empty() || !report.mismatched.is_empty() {
        bail!("{} does not fit this config: {report}", init.display());
    }
    if !report.unexpected.is_empty() {
        tracing::info!(
            init = %init.display(),
            "the checkpoint's association heads are left out: train them again on the new \
             detector's feature cache (mcmot train-heads)"
        );
    }
    Ok(())
}
