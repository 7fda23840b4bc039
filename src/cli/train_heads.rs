//! `mcmot train-heads`: train the association heads (motion, re-identification) of a frozen
//! checkpoint on feature caches (docs/training.md).
use crate::cli::track::num_threads;
use crate::model::DeviceSpec;
use crate::train::heads_config::HeadsConfig;
use crate::train::heads_trainer::{HeadsOptions, HeadsTrainer, HEADS_CHECKPOINT, HEADS_LOG};
use crate::train::run_log::Tail;
use anyhow::{bail, Context, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct TrainHeadsArgs {
    /// The heads recipe, e.g. configs/train/association.toml.
    #[arg(long)]
    pub config: PathBuf,
    /// The checkpoint the heads are added to; its other weights stay as they are.
    #[arg(long)]
    pub init: PathBuf,
    /// Dataset roots (repeatable), each paired with the --cache of the same position.
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Feature cache directories (`mcmot cache-features`), one per --data.
    #[arg(long, required = true)]
    pub cache: Vec<PathBuf>,
    /// Run directory: heads.safetensors and heads-log.jsonl.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
}

pub fn run(args: TrainHeadsArgs) -> Result<()> {
    tch::set_num_threads(num_threads());
    if args.data.len() != args.cache.len() {
        bail!(
            "field `--cache`: give one per --data ({} datasets, {} caches)",
            args.data.len(),
            args.cache.len()
        );
    }
    let config = HeadsConfig::read(&args.config)?;
    let options = HeadsOptions {
        init: args.init,
        data: args.data.into_iter().zip(args.cache).collect(),
        out: args.out.clone(),
        progress: true,
        device: args.device.resolve().context("field `--device`")?,
    };
    let mut trainer = HeadsTrainer::new(config, &options)?;
    let steps = trainer.train(&options)?;
    let tail = Tail::of(&steps, 50);
    let mean = |f: fn(&crate::train::heads_trainer::HeadsStep) -> f64| tail.mean(f);
    println!(
        "last {} steps: loss {:.4} (motion {:.4}, contrastive {:.4}, identity {:.4}), {:.3} s a step",
        tail.len(),
        mean(|s| s.loss),
        mean(|s| s.motion),
        mean(|s| s.contrastive),
        mean(|s| s.identity),
        mean(|s| s.seconds),
    );
    println!(
        "wrote {} and {}",
        args.out.join(HEADS_CHECKPOINT).display(),
        args.out.join(HEADS_LOG).display()
    );
    Ok(())
}
