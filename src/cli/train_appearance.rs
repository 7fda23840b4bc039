//! `mcmot train-appearance`: train the learned appearance head of a frozen checkpoint on its
//! training renders' annotated people (docs/training.md).
use crate::cli::track::num_threads;
use crate::model::DeviceSpec;
use crate::train::appearance_config::AppearanceRecipe;
use crate::train::appearance_trainer::{
    AppearanceOptions, AppearanceTrainer, APPEARANCE_CHECKPOINT, APPEARANCE_LOG,
};
use crate::train::run_log::Tail;
use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct TrainAppearanceArgs {
    /// The recipe, e.g. configs/train/appearance.toml.
    #[arg(long)]
    pub config: PathBuf,
    /// The checkpoint the head is added to; its other weights stay as they are.
    #[arg(long)]
    pub init: PathBuf,
    /// Training dataset roots (repeatable): their training frames' annotated people.
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Run directory: appearance.safetensors and appearance-log.jsonl.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
}

pub fn run(args: TrainAppearanceArgs) -> Result<()> {
    tch::set_num_threads(num_threads());
    let recipe = AppearanceRecipe::read(&args.config)?;
    let options = AppearanceOptions {
        init: args.init,
        data: args.data,
        out: args.out.clone(),
        progress: true,
        device: args.device.resolve().context("field `--device`")?,
    };
    let mut trainer = AppearanceTrainer::new(recipe, &options)?;
    let steps = trainer.train(&options)?;
    let tail = Tail::of(&steps, 100);
    println!(
        "last {} steps: loss {:.4}, {:.0} crops, {:.3} s a step",
        tail.len(),
        tail.mean(|s| s.loss),
        tail.mean(|s| s.crops as f64),
        tail.mean(|s| s.seconds),
    );
    println!(
        "wrote {} and {}",
        args.out.join(APPEARANCE_CHECKPOINT).display(),
        args.out.join(APPEARANCE_LOG).display()
    );
    Ok(())
}
