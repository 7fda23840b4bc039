//! The tracker config chosen on validation data travels inside the checkpoint, as JSON
//! metadata beside the model config, with the association it was tuned for beside it, so
//! `track`, `tune` and `serve` use what training measured.
use super::{
    LearnedConfig, LookConfig, QueriesConfig, SortConfig, SortHeatmapConfig, TrackerConfig,
    TrackerKind,
};
use crate::model::checkpoint::{read_tensors, write_tensors};
use crate::model::mcmot::Mcmot;
use anyhow::{bail, Context, Result};
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::path::Path;

/// The config of `TRACKER_KIND_KEY`'s association, without its kind.
pub const TRACKER_KEY: &str = "tracker";
/// The association `TRACKER_KEY`'s config was chosen for.
pub const TRACKER_KIND_KEY: &str = "tracker_kind";

/// The checkpoint's metadata (its safetensors header only: the tensors are not read).
fn read_metadata(checkpoint: &Path) -> Result<HashMap<String, String>> {
    let not_safetensors = || format!("{} is not a safetensors file", checkpoint.display());
    let mut file = std::fs::File::open(checkpoint)
        .with_context(|| format!("cannot read checkpoint {}", checkpoint.display()))?;
    let mut length = [0u8; 8];
    file.read_exact(&mut length).with_context(not_safetensors)?;
    let length = u64::from_le_bytes(length);
    // safetensors' own limit on a header.
    if length > 100_000_000 {
        bail!("{}", not_safetensors());
    }
    let mut header = vec![0u8; length as usize];
    file.read_exact(&mut header).with_context(not_safetensors)?;
    #[derive(Deserialize)]
    struct Header {
        #[serde(rename = "__metadata__", default)]
        metadata: HashMap<String, String>,
    }
    let header: Header = serde_json::from_slice(&header).with_context(not_safetensors)?;
    Ok(header.metadata)
}

/// The association the checkpoint's tracker config was tuned for; `None` for checkpoints
/// that predate the key.
pub fn read_tracker_kind(checkpoint: &Path) -> Result<Option<TrackerKind>> {
    let Some(json) = read_metadata(checkpoint)?.remove(TRACKER_KIND_KEY) else {
        return Ok(None);
    };
    let kind = serde_json::from_str(&json).with_context(|| {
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

/// The config to track with `checkpoint` by the association `asked` (by default the one it
/// was tuned for): the one it stores, or docs/design.md §9's defaults if it stores none, or
/// one for another association.
pub fn read_tracker_config(checkpoint: &Path, asked: Option<TrackerKind>) -> Result<TrackerConfig> {
    let mut metadata = read_metadata(checkpoint)?;
    let stored_kind = match metadata.remove(TRACKER_KIND_KEY) {
        Some(json) => Some(serde_json::from_str(&json).with_context(|| {
            format!(
                "{}: metadata `{TRACKER_KIND_KEY}` is not a tracker kind: {json}",
                checkpoint.display()
            )
        })?),
        None => None,
    };
    let kind = asked.or(stored_kind).unwrap_or_default();
    let Some(json) = metadata.remove(TRACKER_KEY) else {
        return Ok(TrackerConfig::default_for(kind));
    };
    let malformed = || {
        format!(
            "{}: metadata `{TRACKER_KEY}` is not a tracker config",
            checkpoint.display()
        )
    };
    let stored_kind = stored_kind.unwrap_or_default();
    let config = match parse_config(stored_kind, &json) {
        Ok(config) if stored_kind == kind => config,
        Ok(_) => {
            tracing::warn!(
                tuned_for = stored_kind.name(),
                tracker = kind.name(),
                "the checkpoint's tracker config is for another association: using the defaults"
            );
            TrackerConfig::default_for(kind)
        }
        // Checkpoints written before each kind had its own config store every kind's
        // knobs in one flat table.
        Err(own) => serde_json::from_str::<FlatTrackerConfig>(&json)
            .map(|flat| flat.for_kind(kind))
            .map_err(|_| own)
            .with_context(malformed)?,
    };
    config.validate().with_context(malformed)?;
    Ok(config)
}

/// `json` as the config of `kind`.
fn parse_config(kind: TrackerKind, json: &str) -> serde_json::Result<TrackerConfig> {
    Ok(match kind {
        TrackerKind::Queries => TrackerConfig::Queries(serde_json::from_str(json)?),
        TrackerKind::Sort => TrackerConfig::Sort(serde_json::from_str(json)?),
        TrackerKind::SortHeatmap => TrackerConfig::SortHeatmap(serde_json::from_str(json)?),
    })
}

/// The one table older checkpoints store for every kind (`models/default.safetensors`).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct FlatTrackerConfig {
    track_thresh: f64,
    det_thresh: f64,
    reid_thresh: f64,
    inactive_patience: u32,
    nms_dist: f64,
    min_hits: u32,
    match_dist: f64,
    look_weight: f64,
    look_gate: f64,
    reid_patience: u32,
    reid_gate: f64,
}

impl Default for FlatTrackerConfig {
    fn default() -> Self {
        Self {
            track_thresh: 0.4,
            det_thresh: 0.5,
            reid_thresh: 0.4,
            inactive_patience: 5,
            nms_dist: 0.3,
            min_hits: 2,
            match_dist: 2.0,
            look_weight: 0.0,
            look_gate: 2.5,
            reid_patience: 0,
            reid_gate: 0.15,
        }
    }
}

impl FlatTrackerConfig {
    /// The knobs `kind` reads, as its tracker read them from the flat table.
    fn for_kind(self, kind: TrackerKind) -> TrackerConfig {
        let sort = SortConfig {
            det_thresh: self.det_thresh,
            track_thresh: self.track_thresh,
            nms_dist: self.nms_dist,
            min_hits: self.min_hits,
            match_dist: self.match_dist,
            inactive_patience: self.inactive_patience,
            ..SortConfig::default()
        };
        match kind {
            TrackerKind::Queries => TrackerConfig::Queries(QueriesConfig {
                track_thresh: self.track_thresh,
                det_thresh: self.det_thresh,
                reid_thresh: self.reid_thresh,
                inactive_patience: self.inactive_patience,
                nms_dist: self.nms_dist,
            }),
            TrackerKind::Sort => TrackerConfig::Sort(sort),
            TrackerKind::SortHeatmap => TrackerConfig::SortHeatmap(SortHeatmapConfig {
                sort,
                looks: LookConfig {
                    look_weight: self.look_weight,
                    look_gate: self.look_gate,
                    reid_patience: self.reid_patience,
                    reid_gate: self.reid_gate,
                    ..LookConfig::default()
                },
                learned: LearnedConfig::default(),
            }),
        }
    }
}

/// Saves the model like `checkpoint::save`, plus the tracker config and its kind.
pub fn save_with_tracker(model: &Mcmot, tracker: &TrackerConfig, path: &Path) -> Result<()> {
    crate::model::checkpoint::save(model, path)?;
    store_tracker_config(path, tracker, path)
}

/// Writes the checkpoint `from` to `to` (which may be the same file) with `tracker` as its
/// tracker config and its kind beside it; the tensors and the model config are copied
/// unchanged.
pub fn store_tracker_config(from: &Path, tracker: &TrackerConfig, to: &Path) -> Result<()> {
    tracker.validate()?;
    let config = match tracker {
        TrackerConfig::Queries(config) => serde_json::to_string(config)?,
        TrackerConfig::Sort(config) => serde_json::to_string(config)?,
        TrackerConfig::SortHeatmap(config) => serde_json::to_string(config)?,
    };
    let (tensors, mut metadata): (BTreeMap<_, _>, HashMap<_, _>) = read_tensors(from)?;
    metadata.insert(TRACKER_KEY.to_string(), config);
    metadata.insert(
        TRACKER_KIND_KEY.to_string(),
        serde_json::to_string(&tracker.kind())?,
    );
    write_tensors(to, &tensors, metadata)
}
