//! `mcmot train`: run a training recipe on a WILDTRACK-format dataset.
use crate::cli::track::num_threads;
use crate::model::DeviceSpec;
use crate::train::init_backbone::init_backbone;
use crate::train::trainer::{BEST, LATEST, LOG};
use crate::train::{TrainConfig, TrainOptions, Trainer};
use anyhow::{bail, Context, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// Training recipe, e.g. configs/train/synth-small.toml.
    #[arg(long)]
    pub config: PathBuf,
    /// Dataset root in the WILDTRACK layout (its first 90% of frames train, the rest validate).
    #[arg(long)]
    pub data: PathBuf,
    /// More datasets to train on (repeatable), each with its own scene.toml: their training
    /// frames join --data's, drawn uniformly; --data alone validates.
    #[arg(long, conflicts_with_all = ["scene", "cameras"])]
    pub extra_data: Vec<PathBuf>,
    /// Scene config; defaults to the dataset's own scene.toml.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Run directory: checkpoints, log.jsonl, resume state.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the run in --out from where it stopped.
    #[arg(long)]
    pub resume: bool,
    /// Start from this checkpoint's weights (fine-tuning), in place of the recipe's `init`.
    #[arg(long, conflicts_with = "resume")]
    pub init: Option<PathBuf>,
    /// Start the backbone from these pretrained weights (e.g. torchvision's, converted by
    /// scripts/convert_torchvision.py) and the rest of the model from its initialization.
    #[arg(long, conflicts_with_all = ["resume", "init"])]
    pub init_backbone: Option<PathBuf>,
    /// Stop after this many steps (resume later with --resume).
    #[arg(long)]
    pub stop_at: Option<u64>,
    /// Train on these cameras only (comma-separated ids), e.g. the single-view ablation.
    #[arg(long, value_delimiter = ',')]
    pub cameras: Option<Vec<String>>,
    /// Where the model trains: `auto` (the first CUDA device libtorch sees, else the CPU),
    /// `cpu`, `cuda` or `cuda:N`.
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
}

pub fn run(args: TrainArgs) -> Result<()> {
    tch::set_num_threads(num_threads());
    let mut config = TrainConfig::read(&args.config)?;
    if let Some(init) = &args.init {
        config.init = Some(std::path::absolute(init)?);
    }
    if let (Some(_), Some(init)) = (&args.init_backbone, &config.init) {
        bail!(
            "--init-backbone: the recipe {} already starts from the checkpoint {} (field \
             `init`); use one or the other",
            args.config.display(),
            init.display()
        );
    }
    let steps = config.steps;
    let options = TrainOptions {
        data: args.data,
        scene: args.scene,
        extra_data: args.extra_data,
        out: args.out.clone(),
        resume: args.resume,
        stop_at: args.stop_at,
        cameras: args.cameras,
        progress: true,
        device: args.device.resolve().context("field `--device`")?,
    };
    let mut trainer = Trainer::new(config, &options)?;
    if let Some(file) = &args.init_backbone {
        let init = init_backbone(trainer.model(), file)?;
        print!("--init-backbone {}:\n{init}", file.display());
    }
    let started = std::time::Instant::now();
    let validations = trainer.train(&options)?;
    let reached = args.stop_at.unwrap_or(steps).min(steps);
    if reached == steps {
        let best = args.out.join(BEST);
        let tracker = trainer.choose_det_thresh(&best)?;
        println!(
            "det_thresh chosen on validation: {} (stored in {})",
            tracker.det_thresh(),
            best.display()
        );
    }
    if let Some(last) = validations.last() {
        println!(
            "last validation (step {}): IDF1 {:.3}, MOTA {:.3}",
            last.step, last.idf1, last.mota
        );
    }
    println!(
        "trained to step {reached} in {:.0} s -> {} ({}, {}, {})",
        started.elapsed().as_secs_f64(),
        args.out.display(),
        LATEST,
        BEST,
        LOG
    );
    Ok(())
}
