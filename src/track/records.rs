//! Tracks as rows of the BEV track file: what `mcmot track` and `mcmot replay` both write.
use super::{Track, TrackStatus};
use crate::eval::bev_tracks::BevTrackRow;

/// The active tracks at a dataset frame, one row each.
pub fn bev_rows<'a>(frame: u32, tracks: impl IntoIterator<Item = &'a Track>) -> Vec<BevTrackRow> {
    tracks
        .into_iter()
        .filter(|t| t.status == TrackStatus::Active)
        .map(|t| BevTrackRow {
            frame: frame as i64,
            id: t.id as i64,
            cylinder: t.cylinder,
            score: t.score,
        })
        .collect()
}
