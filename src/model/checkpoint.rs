//! Checkpoints (docs/design.md §7): one safetensors file with every parameter and batch-norm statistic
//! under its DETR-style name, and the model config as JSON metadata.
use super::config::ModelConfig;
use super::mcmot::Mcmot;
use anyhow::{bail, Context};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use tch::{nn, Device, Kind, Tensor};

/// Metadata key of the JSON model config.
pub const CONFIG_KEY: &str = "mcmot_config";

#[derive(Debug, Clone, PartialEq)]
pub struct ShapeMismatch {
    pub name: String,
    pub expected: Vec<i64>,
    pub found: Vec<i64>,
}

/// What a (partial) load found, by name.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoadReport {
    /// In the model, not in the file: left as initialized.
    pub missing: Vec<String>,
    /// In the file, not in the model: ignored.
    pub unexpected: Vec<String>,
    /// In both with different shapes: left as initialized.
    pub mismatched: Vec<ShapeMismatch>,
    /// Copied into the model.
    pub loaded: usize,
}

impl LoadReport {
    pub fn is_exact(&self) -> bool {
        self.missing.is_empty() && self.unexpected.is_empty() && self.mismatched.is_empty()
    }
}

impl std::fmt::Display for LoadReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} tensors loaded", self.loaded)?;
        if !self.missing.is_empty() {
            write!(f, "; missing: {}", self.missing.join(", "))?;
        }
        if !self.unexpected.is_empty() {
            write!(f, "; unexpected: {}", self.unexpected.join(", "))?;
        }
        for m in &self.mismatched {
            write!(
                f,
                "; `{}` has shape {:?} in the file, {:?} in the model",
                m.name, m.found, m.expected
            )?;
        }
        Ok(())
    }
}

fn tensor_from_view(view: &TensorView) -> anyhow::Result<Tensor> {
    let kind = match view.dtype() {
        Dtype::F32 => Kind::Float,
        Dtype::F64 => Kind::Double,
        Dtype::F16 => Kind::Half,
        Dtype::BF16 => Kind::BFloat16,
        Dtype::I64 => Kind::Int64,
        other => bail!("unsupported tensor dtype {other:?}"),
    };
    let shape: Vec<i64> = view.shape().iter().map(|&s| s as i64).collect();
    Ok(Tensor::f_from_data_size(view.data(), &shape, kind)?)
}

/// All tensors of a safetensors file, by name, with its metadata.
pub fn read_tensors(
    path: &Path,
) -> anyhow::Result<(BTreeMap<String, Tensor>, HashMap<String, String>)> {
    let bytes =
        std::fs::read(path).with_context(|| format!("reading checkpoint {}", path.display()))?;
    let (_, metadata) = SafeTensors::read_metadata(&bytes)
        .with_context(|| format!("{} is not a safetensors file", path.display()))?;
    let file = SafeTensors::deserialize(&bytes)
        .with_context(|| format!("{} is not a safetensors file", path.display()))?;
    let mut tensors = BTreeMap::new();
    for (name, view) in file.tensors() {
        let tensor = tensor_from_view(&view)
            .with_context(|| format!("tensor `{name}` in {}", path.display()))?;
        tensors.insert(name, tensor);
    }
    Ok((tensors, metadata.metadata().clone().unwrap_or_default()))
}

/// Copies every tensor whose name and shape match into the store; reports the rest by name.
pub fn load_into(vs: &nn::VarStore, tensors: &BTreeMap<String, Tensor>) -> LoadReport {
    let mut report = LoadReport::default();
    let mut variables: Vec<_> = vs.variables().into_iter().collect();
    variables.sort_by(|a, b| a.0.cmp(&b.0));
    tch::no_grad(|| {
        for (name, mut target) in variables {
            match tensors.get(&name) {
                None => report.missing.push(name),
                Some(source) if source.size() != target.size() => {
                    report.mismatched.push(ShapeMismatch {
                        name,
                        expected: target.size(),
                        found: source.size(),
                    })
                }
                Some(source) => {
                    target.copy_(&source.to_kind(target.kind()).to_device(target.device()));
                    report.loaded += 1;
                }
            }
        }
    });
    let known = vs.variables();
    report.unexpected = tensors
        .keys()
        .filter(|name| !known.contains_key(*name))
        .cloned()
        .collect();
    report
}

/// Writes named tensors (float32, CPU, contiguous) with metadata.
pub fn write_tensors(
    path: &Path,
    tensors: &BTreeMap<String, Tensor>,
    metadata: HashMap<String, String>,
) -> anyhow::Result<()> {
    let buffers: Vec<(String, Vec<usize>, Vec<u8>)> = tensors
        .iter()
        .map(|(name, tensor)| {
            let t = tensor
                .detach()
                .to_kind(Kind::Float)
                .to_device(Device::Cpu)
                .contiguous();
            let shape: Vec<usize> = t.size().iter().map(|&s| s as usize).collect();
            let mut bytes = vec![0u8; t.numel() * 4];
            t.copy_data_u8(&mut bytes, t.numel());
            (name.clone(), shape, bytes)
        })
        .collect();
    let views = buffers
        .iter()
        .map(|(name, shape, bytes)| {
            Ok((
                name.as_str(),
                TensorView::new(Dtype::F32, shape.clone(), bytes)?,
            ))
        })
        .collect::<Result<Vec<_>, safetensors::SafeTensorError>>()?;
    safetensors::serialize_to_file(views, &Some(metadata), path)
        .with_context(|| format!("writing checkpoint {}", path.display()))?;
    Ok(())
}

/// Saves every parameter and buffer with the config as metadata.
pub fn save(model: &Mcmot, path: &Path) -> anyhow::Result<()> {
    let tensors: BTreeMap<_, _> = model.var_store().variables().into_iter().collect();
    let metadata = HashMap::from([(CONFIG_KEY.to_string(), model.config().to_json())]);
    write_tensors(path, &tensors, metadata)
}

/// The config stored in a checkpoint.
pub fn read_config(path: &Path) -> anyhow::Result<ModelConfig> {
    let (_, metadata) = read_tensors(path)?;
    config_from_metadata(&metadata, path)
}

fn config_from_metadata(
    metadata: &HashMap<String, String>,
    path: &Path,
) -> anyhow::Result<ModelConfig> {
    let json = metadata.get(CONFIG_KEY).with_context(|| {
        format!(
            "{} has no `{CONFIG_KEY}` metadata: not an mcmot checkpoint",
            path.display()
        )
    })?;
    ModelConfig::from_json(json).with_context(|| format!("model config in {}", path.display()))
}

/// Rebuilds the model a checkpoint describes and loads it; every name and shape must match.
pub fn load(path: &Path, device: Device) -> anyhow::Result<Mcmot> {
    let (tensors, metadata) = read_tensors(path)?;
    let config = config_from_metadata(&metadata, path)?;
    let model = Mcmot::new(config, device)?;
    let report = load_into(model.var_store(), &tensors);
    if !report.is_exact() {
        bail!(
            "checkpoint {} does not match its config: {report}",
            path.display()
        );
    }
    Ok(model)
}

/// `load`, laid out for inference in `kind` (`Mcmot::prepare_for_inference`): tracking and
/// serving.
pub fn load_for_inference(path: &Path, device: Device, kind: Kind) -> anyhow::Result<Mcmot> {
    let mut model = load(path, device)?;
    model.prepare_for_inference(kind);
    Ok(model)
}

/// Loads a checkpoint into an existing model whose every name and shape it must match.
pub fn load_exact(model: &Mcmot, path: &Path) -> anyhow::Result<()> {
    let report = load_partial(model, path)?;
    if !report.is_exact() {
        bail!("{} does not fit this config: {report}", path.display());
    }
    Ok(())
}

/// Loads whatever matches by name and shape (e.g. a DETR checkpoint) into an existing model.
pub fn load_partial(model: &Mcmot, path: &Path) -> anyhow::Result<LoadReport> {
    let (tensors, _) = read_tensors(path)?;
    Ok(load_into(model.var_store(), &tensors))
}

/// Loads a checkpoint into a model that adds new parts to it (`is_new` says which tensor
/// names they have): every other tensor must be in the file with its shape, and the file
/// may hold nothing the model lacks.
pub fn load_adding(
    model: &Mcmot,
    path: &Path,
    is_new: impl Fn(&str) -> bool,
) -> anyhow::Result<()> {
    let report = load_partial(model, path)?;
    if !report.unexpected.is_empty() || !report.mismatched.is_empty() {
        anyhow::bail!("{}: {report}", path.display());
    }
    if let Some(stray) = report.missing.iter().find(|name| !is_new(name)) {
        anyhow::bail!("{}: tensor `{stray}` is missing", path.display());
    }
    Ok(())
}
