//! The tracker thresholds chosen on validation data travel inside the checkpoint, as JSON
//! metadata beside the model config, so `track` and `serve` use what training measured.
use super::{TrackerConfig, TrackerKind};
use crate::model::checkpoint::{read_tensors, write_tensors};
use crate::model::mcmot::Mcmot;
use anyhow::{Context, Result};
use safetensors::SafeTensors;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

pub const TRACKER_KEY: &str = "tracker";
/// The association `TRACKER_KEY`'s thresholds were chosen for.
pub const TRACKER_KIND_KEY: &str = "tracker_kind";

/// The association the checkpoint's tracker config was tuned for; `None` for checkpoints
/// that predate the key.
pub fn read_tracker_kind(checkpoint: &Path) -> Result<Option<TrackerKind>> {
    let bytes = std::fs::read(checkpoint)
        .with_context(|| format!("cannot read checkpoint {}", checkpoint.display()))?;
    let (_, header) = SafeTensors::read_metadata(&bytes)
        .with_context(|| format!("{} is not a safetensors file", checkpoint.display()))?;
    let Some(json) = header
        .metadata()
        .as_ref()
        .and_then(|m| m.get(TRACKER_KIND_KEY))
    else {
        return Ok(None);
    };
    let kind = serde_json::from_str(json).with_context(|| {
        format!(
            "{}: metadata `{TRACKER_KIND_KEY}` is not a tracker kind: {json}",
            checkpoint.display()
        )
    })?;
    Ok(Some(kind))
}

/// The tracker to use with `checkpoint`: the one asked for, else the one its thresholds were
/// tuned for, else Trackformer's track queries.
pub fn resolve_tracker_kind(asked: Option<TrackerKind>, checkpoint: &Path) -> Result<TrackerKind> {
    match asked {
        Some(kind) => Ok(kind),
        None => Ok(read_tracker_kind(checkpoint)?.unwrap_or_default()),
    }
}

/// The checkpoint's tracker config, or the defaults of docs/design.md §9 if it stores none.
pub fn read_tracker_config(checkpoint: &Path) -> Result<TrackerConfig> {
    let bytes = std::fs::read(checkpoint)
        .with_context(|| format!("cannot read checkpoint {}", checkpoint.display()))?;
    let (_, header) = SafeTensors::read_metadata(&bytes)
        .with_context(|| format!("{} is not a safetensors file", checkpoint.display()))?;
    let Some(json) = header.metadata().as_ref().and_then(|m| m.get(TRACKER_KEY)) else {
        return Ok(TrackerConfig::default());
    };
    let config: TrackerConfig = serde_json::from_str(json).with_context(|| {
        format!(
            "{}: metadata `{TRACKER_KEY}` is not a tracker config",
            checkpoint.display()
        )
    })?;
    config.validate()?;
    Ok(config)
}

/// Saves the model like `checkpoint::save`, plus the tracker config and its kind.
pub fn save_with_tracker(
    model: &Mcmot,
    tracker: &TrackerConfig,
    kind: TrackerKind,
    path: &Path,
) -> Result<()> {
    crate::model::checkpoint::save(model, path)?;
    store_tracker_config(path, tracker, kind, path)
}

/// Writes the checkpoint `from` to `to` (which may be the same file) with `tracker` as its
/// tracker config, tuned for `kind`; the tensors and the model config are copied unchanged.
pub fn store_tracker_config(
    from: &Path,
    tracker: &TrackerConfig,
    kind: TrackerKind,
    to: &Path,
) -> Result<()> {
    tracker.validate()?;
    let (tensors, mut metadata): (BTreeMap<_, _>, HashMap<_, _>) = read_tensors(from)?;
    metadata.insert(TRACKER_KEY.to_string(), serde_json::to_string(tracker)?);
    metadata.insert(TRACKER_KIND_KEY.to_string(), serde_json::to_string(&kind)?);
    write_tensors(to, &tensors, metadata)
}
