//! `mcmot cache-features`: run a checkpoint's frozen backbone and lift over a dataset, for
//! several augmented renders of every frame, into a feature cache that `mcmot train-heads`
//! reads (docs/training.md).
use crate::cli::track::num_threads;
use crate::dataset::Dataset;
use crate::model::checkpoint::load;
use crate::model::DeviceSpec;
use crate::train::feature_cache::{write_cache, CacheRecipe};
use crate::train::heads_config::HeadsConfig;
use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct CacheFeaturesArgs {
    /// The checkpoint whose backbone and lift are cached (and stay frozen).
    #[arg(long)]
    pub model: PathBuf,
    /// Dataset root in the WILDTRACK layout, with its scene.toml.
    #[arg(long)]
    pub data: PathBuf,
    /// The heads recipe: its `renders`, `seed` and `[augment]`.
    #[arg(long)]
    pub config: PathBuf,
    /// Cache directory: one render-<r>.safetensors per render.
    #[arg(long)]
    pub out: PathBuf,
    /// Added to the recipe's seed, so each dataset of a run gets its own draws.
    #[arg(long, default_value_t = 0)]
    pub seed_offset: u64,
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
}

pub fn run(args: CacheFeaturesArgs) -> Result<()> {
    tch::set_num_threads(num_threads());
    let config = HeadsConfig::read(&args.config)?;
    let device = args.device.resolve().context("field `--device`")?;
    let mut model = load(&args.model, device).context("--model")?;
    model.use_channels_last();
    let dataset = Dataset::open(&args.data, None)?;
    let recipe = CacheRecipe {
        renders: config.renders,
        augment: &config.augment,
        seed: config.seed + args.seed_offset,
        colour_heights: &config.heads.colour_heights,
    };
    let written = write_cache(&model, &dataset, &args.out, &recipe, true)?;
    for path in written {
        println!("wrote {}", path.display());
    }
    Ok(())
}
