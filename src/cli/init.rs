//! `mcmot init`: a randomly initialized checkpoint for a model config, for tests, benchmarks
//! and serving before training.
use crate::model::{checkpoint, Mcmot, ModelConfig};
use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct InitArgs {
    /// Model config (TOML), e.g. configs/model/small.toml.
    #[arg(long)]
    pub config: PathBuf,
    /// Where to write the safetensors checkpoint.
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of the random initialization; the same seed writes the same weights on CPUs of one
    /// kind (torch's vectorised random kernels differ between AVX2 and AVX-512; with
    /// ATEN_CPU_CAPABILITY=default every x86 CPU writes the same).
    #[arg(long, default_value_t = 0)]
    pub seed: i64,
}

pub fn run(args: InitArgs) -> Result<()> {
    let config = ModelConfig::from_file(&args.config)?;
    tch::manual_seed(args.seed);
    let model = Mcmot::new(config, tch::Device::Cpu)?;
    checkpoint::save(&model, &args.out)?;
    tracing::info!(
        checkpoint = %args.out.display(),
        model = %model.config().name,
        parameters = model.trainable_parameter_count(),
        seed = args.seed,
        "wrote an initialized checkpoint"
    );
    Ok(())
}
