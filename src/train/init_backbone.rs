//! `mcmot train --init-backbone FILE`: starts the backbone from pretrained ResNet weights,
//! e.g. torchvision's converted by scripts/convert_torchvision.py, and everything else from
//! its initialization.
//!
//! The file holds backbone tensors only, under the model's names (`backbone.0.body.conv1.weight`,
//! …). A tensor the model builds must have the model's shape, or nothing is loaded; a tensor
//! of a stage the model config does not build (layer4 for a `c4` output) is ignored and listed.
use crate::model::checkpoint::{load_into, read_tensors};
use crate::model::mcmot::Mcmot;
use anyhow::{bail, Context, Result};
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

/// Where the backbone's ResNet body lives in the model (torchvision's names below it).
pub const BACKBONE_BODY: &str = "backbone.0.body.";

/// What a backbone initialization did, by tensor name.
#[derive(Debug, Clone, PartialEq)]
pub struct BackboneInit {
    /// Copied from the file into the model.
    pub loaded: Vec<String>,
    /// In the file, but of a part the model config does not build.
    pub ignored: Vec<String>,
    /// In the model, not in the file: left as initialized.
    pub left: Vec<String>,
}

/// Loads the backbone tensors of `file` into `model` (see the module doc).
pub fn init_backbone(model: &Mcmot, file: &Path) -> Result<BackboneInit> {
    let (tensors, _) = read_tensors(file).with_context(|| {
        format!(
            "--init-backbone {}: a safetensors file is needed (scripts/convert_torchvision.py \
             turns a torchvision .pth into one)",
            file.display()
        )
    })?;
    let variables = model.var_store().variables();
    let mut usable = BTreeMap::new();
    let mut ignored = Vec::new();
    for (name, tensor) in tensors {
        if !name.starts_with(BACKBONE_BODY) {
            bail!(
                "--init-backbone {}: tensor `{name}` is not under `{BACKBONE_BODY}`; the file \
                 must hold backbone weights only (scripts/convert_torchvision.py writes them)",
                file.display()
            );
        }
        match variables.get(&name) {
            None => ignored.push(name),
            Some(target) if target.size() != tensor.size() => bail!(
                "--init-backbone {}: tensor `{name}` has shape {:?} in the file but {:?} in the \
                 model (check the model config's backbone `kind` and `resnet_width`)",
                file.display(),
                tensor.size(),
                target.size()
            ),
            Some(_) => {
                usable.insert(name, tensor);
            }
        }
    }
    if usable.is_empty() {
        bail!(
            "--init-backbone {}: none of its {} tensors is in this model's backbone (is the model \
             config's backbone a ResNet of the same kind?)",
            file.display(),
            ignored.len()
        );
    }
    let report = load_into(model.var_store(), &usable);
    Ok(BackboneInit {
        loaded: usable.into_keys().collect(),
        ignored,
        left: report.missing,
    })
}

impl fmt::Display for BackboneInit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let lists = [
            ("loaded", &self.loaded),
            ("ignored, not built by this model config", &self.ignored),
            ("left as initialized", &self.left),
        ];
        for (title, names) in lists {
            writeln!(f, "{title} ({}):", names.len())?;
            for name in names {
                writeln!(f, "  {name}")?;
            }
        }
        Ok(())
    }
}
