//! What re-identifies a lost track by appearance alone: its colour look or its learned
//! embedding, each with its own patience, gate and walking speed.
use super::SortTrack;
use crate::track::{Detection, LearnedConfig, LookConfig};

/// The appearance that re-identifies lost tracks, with its knobs.
#[derive(Debug, Clone, Copy)]
pub(super) enum ReidCue {
    Looks(LookConfig),
    Embeddings(LearnedConfig),
}

impl ReidCue {
    /// (patience in steps, gate, walking speed in m/s).
    pub(super) fn rule(self) -> (u32, f64, f64) {
        match self {
            Self::Looks(l) => (l.reid_patience, l.reid_gate, l.reid_speed),
            Self::Embeddings(l) => (
                l.embedding_reid_patience,
                l.embedding_reid_gate,
                l.embedding_reid_speed,
            ),
        }
    }

    /// The appearance distance of a track and a detection, when both have one.
    pub(super) fn distance(self, track: &SortTrack, d: &Detection) -> Option<f64> {
        match self {
            Self::Looks(_) => Some(track.look.as_ref()?.distance(d.look.as_ref()?)),
            Self::Embeddings(_) => Some(track.embedding.as_ref()?.distance(d.embedding.as_ref()?)),
        }
    }
}
