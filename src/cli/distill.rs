//! `mcmot distill`: train a cheaper backbone to reproduce a checkpoint's own, on renders
//! (docs/training.md, "A cheaper backbone").
use crate::cli::track::num_threads;
use crate::model::DeviceSpec;
use crate::train::distill_config::DistillRecipe;
use crate::train::distiller::{DistillOptions, Distiller, DISTILL_LOG, STUDENT_CHECKPOINT};
use crate::train::run_log::Tail;
use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct DistillArgs {
    /// The recipe, e.g. configs/train/distill.toml.
    #[arg(long)]
    pub config: PathBuf,
    /// The checkpoint whose backbone the student learns; its other tensors and its tracker
    /// config carry over.
    #[arg(long)]
    pub teacher: PathBuf,
    /// Dataset roots (repeatable): their training frames train, their test frames validate.
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Run directory: student.safetensors and distill-log.jsonl.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
}

pub fn run(args: DistillArgs) -> Result<()> {
    tch::set_num_threads(num_threads());
    let recipe = DistillRecipe::read(&args.config)?;
    let options = DistillOptions {
        teacher: args.teacher,
        data: args.data,
        out: args.out.clone(),
        progress: true,
        device: args.device.resolve().context("field `--device`")?,
    };
    let mut distiller = Distiller::new(recipe, &options)?;
    let report = distiller.train(&options)?;
    let tail = Tail::of(&report.steps, 100);
    println!(
        "last {} steps: loss {:.4}, {:.3} s a step",
        tail.len(),
        tail.mean(|s| s.loss),
        tail.mean(|s| s.seconds),
    );
    let (before, after) = (report.validation_before, report.validation_after);
    println!(
        "held-out loss over the map {:.4} before, {:.4} after",
        before.map, after.map
    );
    if let (Some(before), Some(after)) = (before.lift, after.lift) {
        println!("held-out loss at the lift's samples {before:.4} before, {after:.4} after");
    }
    println!(
        "wrote {} and {}",
        args.out.join(STUDENT_CHECKPOINT).display(),
        args.out.join(DISTILL_LOG).display()
    );
    Ok(())
}
