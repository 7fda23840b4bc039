//! Tracks as rows of the BEV track file: what `mcmot track` and `mcmot replay` both write.
use super::Track;
use crate::eval::bev_tracks::BevTrackRow;

/// The tracks reported at a dataset frame (detected or predicted), one row each.
pub fn bev_rows<'a>(frame: u32, tracks: impl IntoIterator<Item = &'a Track>) -> Vec<BevTrackRow> {
    tracks
        .into_iter()
        .filter(|t| t.status.is_reported())
        .map(|t| BevTrackRow {
            frame: frame as i64,
            id: t.id as i64,
            cylinder: t.cylinder,
            score: t.score,
        })
        .collect()
}
