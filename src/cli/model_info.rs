//! `mcmot model-info`: every saved tensor's name and shape, and the parameter counts, for a
//! model config (a model summary; the names are the checkpoint's names).
use crate::model::{Mcmot, ModelConfig};
use anyhow::Result;
use serde::Serialize;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct ModelInfoArgs {
    /// Model config (TOML), e.g. configs/model/small.toml.
    #[arg(long)]
    pub config: PathBuf,
    /// Print JSON `{parameters: [{name, shape}], total}` instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize, Debug)]
pub struct ParameterInfo {
    pub name: String,
    pub shape: Vec<i64>,
}

#[derive(Serialize, Debug)]
pub struct ModelInfo {
    pub name: String,
    pub parameters: Vec<ParameterInfo>,
    /// Elements of every saved tensor, batch-norm statistics included.
    pub total: i64,
    /// Elements that training updates.
    pub trainable: i64,
}

pub fn model_info(config: ModelConfig) -> Result<ModelInfo> {
    let name = config.name.clone();
    let model = Mcmot::new(config, tch::Device::Cpu)?;
    let parameters: Vec<ParameterInfo> = model
        .parameter_shapes()
        .into_iter()
        .map(|(name, shape)| ParameterInfo { name, shape })
        .collect();
    let total = parameters
        .iter()
        .map(|p| p.shape.iter().product::<i64>())
        .sum();
    Ok(ModelInfo {
        name,
        parameters,
        total,
        trainable: model.trainable_parameter_count(),
    })
}

pub fn run(args: ModelInfoArgs) -> Result<()> {
    let info = model_info(ModelConfig::from_file(&args.config)?)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&info)?);
        return Ok(());
    }
    let width = info
        .parameters
        .iter()
        .map(|p| p.name.len())
        .max()
        .unwrap_or(0);
    for p in &info.parameters {
        let count: i64 = p.shape.iter().product();
        println!(
            "{:width$}  {:>16}  {count:>10}",
            p.name,
            format!("{:?}", p.shape)
        );
    }
    println!(
        "{}: {} tensors, {} parameters ({} trainable)",
        info.name,
        info.parameters.len(),
        info.total,
        info.trainable
    );
    Ok(())
}
