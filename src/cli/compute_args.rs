//! `--device` and `--precision`, shared by every command that runs the model.
use crate::model::{DeviceSpec, Precision};
use anyhow::{Context, Result};
use tch::{Device, Kind};

#[derive(clap::Args, Debug, Clone)]
pub struct ComputeArgs {
    /// Where the model runs: `auto` (the first CUDA device libtorch sees, else the CPU),
    /// `cpu`, `cuda` or `cuda:N`.
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
    /// What the heavy layers compute in: `auto` (bf16 where the hardware has native bf16:
    /// AMX or AVX512-BF16 CPUs, CUDA), `fp32` or `bf16`.
    #[arg(long, value_enum, default_value = "auto")]
    pub precision: Precision,
}

impl ComputeArgs {
    /// The device and compute kind; an absent device or unusable precision names its flag.
    pub fn resolve(&self) -> Result<(Device, Kind)> {
        let device = self.device.resolve().context("field `--device`")?;
        let kind = self
            .precision
            .resolve(device)
            .context("field `--precision`")?;
        Ok((device, kind))
    }
}
