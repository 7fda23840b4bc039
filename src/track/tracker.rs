//! Trackformer's state machine on the ground plane (docs/design.md §9). Per timestep the model
//! scores every track query (active and inactive tracks) and every object query; this file
//! decides which tracks stay, which sleep, which wake up, and which detections start new ids.
use super::config::QueriesConfig;
use super::{Detection, Elapsed};
use crate::geometry::Cylinder;
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrackStatus {
    /// Detected this step.
    Active,
    /// Missed this step, kept for a few steps and possibly revived under its id.
    Inactive,
    /// Missed this step but still reported, at the tracker's prediction (SORT's
    /// `report_coasting`).
    Predicted,
}

impl TrackStatus {
    /// Whether the track is reported as present this step (detected or predicted).
    pub fn is_reported(self) -> bool {
        self != TrackStatus::Inactive
    }
}

/// What the decoder said about one query this step.
#[derive(Debug, Clone, PartialEq)]
pub struct QueryOutput {
    /// p(person), from a softmax over the two class logits.
    pub score: f64,
    pub cylinder: Cylinder,
    /// The query's final decoder embedding: the track query of the next step.
    pub embedding: Vec<f32>,
}

impl QueryOutput {
    /// This query as a detection for SORT, which has no use for its embedding.
    pub fn detection(&self) -> Detection {
        Detection {
            score: self.score,
            cylinder: self.cylinder,
            look: None,
            previous: None,
            embedding: None,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Track {
    pub id: u64,
    pub status: TrackStatus,
    pub score: f64,
    pub cylinder: Cylinder,
    /// Consecutive steps spent inactive.
    pub inactive_steps: u32,
}

/// A track and the decoder embedding its query carries into the next step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct QueryTrack {
    track: Track,
    embedding: Vec<f32>,
}

/// The query the model gets for one track: its embedding and its last cylinder as reference.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackQuery<'a> {
    pub track_id: u64,
    pub embedding: &'a [f32],
    pub cylinder: Cylinder,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tracker {
    config: QueriesConfig,
    tracks: Vec<QueryTrack>,
    next_id: u64,
}

impl Tracker {
    pub fn new(config: QueriesConfig) -> Self {
        Self {
            config,
            tracks: Vec::new(),
            next_id: 1,
        }
    }

    /// Every live track, active and inactive, in the order their queries are fed.
    pub fn tracks(&self) -> impl ExactSizeIterator<Item = &Track> {
        self.tracks.iter().map(|t| &t.track)
    }

    pub fn active_tracks(&self) -> impl Iterator<Item = &Track> {
        self.tracks().filter(|t| t.status == TrackStatus::Active)
    }

    /// The track queries of the next step, one per entry of `tracks()`, in that order.
    pub fn track_queries(&self) -> Vec<TrackQuery<'_>> {
        self.tracks
            .iter()
            .map(|t| TrackQuery {
                track_id: t.track.id,
                embedding: &t.embedding,
                cylinder: t.track.cylinder,
            })
            .collect()
    }

    /// Applies one step: `track_outputs[i]` answers `track_queries()[i]`; `object_outputs`
    /// are the object queries. Ids are never reused.
    pub fn update(
        &mut self,
        track_outputs: &[QueryOutput],
        object_outputs: &[QueryOutput],
    ) -> Result<()> {
        self.update_after(track_outputs, object_outputs, Elapsed::ONE_STEP)
    }

    /// `update` for a step `elapsed` after the one before: a sleeping track counts its whole
    /// steps against `inactive_patience`.
    pub fn update_after(
        &mut self,
        track_outputs: &[QueryOutput],
        object_outputs: &[QueryOutput],
        elapsed: Elapsed,
    ) -> Result<()> {
        if track_outputs.len() != self.tracks.len() {
            bail!(
                "tracker got {} track outputs for {} track queries",
                track_outputs.len(),
                self.tracks.len()
            );
        }
        let config = self.config;
        for (QueryTrack { track, embedding }, out) in self.tracks.iter_mut().zip(track_outputs) {
            let threshold = match track.status {
                TrackStatus::Active => config.track_thresh,
                TrackStatus::Inactive | TrackStatus::Predicted => config.reid_thresh,
            };
            if out.score > threshold {
                track.status = TrackStatus::Active;
                track.score = out.score;
                track.cylinder = out.cylinder;
                embedding.clone_from(&out.embedding);
                track.inactive_steps = 0;
            } else {
                // A sleeping track keeps its last confident state, which re-identification
                // compares against, but its score follows the model.
                track.score = out.score;
                if track.status == TrackStatus::Inactive {
                    track.inactive_steps =
                        track.inactive_steps.saturating_add(elapsed.whole_steps());
                }
                track.status = TrackStatus::Inactive;
            }
        }
        self.tracks.retain(|QueryTrack { track, .. }| {
            track.status == TrackStatus::Active || track.inactive_steps < config.inactive_patience
        });
        self.end_duplicate_tracks();

        let mut candidates: Vec<&QueryOutput> = object_outputs
            .iter()
            .filter(|o| o.score > config.det_thresh && o.cylinder.is_finite())
            .collect();
        candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
        for detection in candidates {
            let duplicate = self
                .active_tracks()
                .any(|t| t.cylinder.ground_distance(&detection.cylinder) < config.nms_dist);
            if duplicate {
                continue;
            }
            self.tracks.push(QueryTrack {
                track: Track {
                    id: self.next_id,
                    status: TrackStatus::Active,
                    score: detection.score,
                    cylinder: detection.cylinder,
                    inactive_steps: 0,
                },
                embedding: detection.embedding.clone(),
            });
            self.next_id += 1;
        }
        Ok(())
    }

    /// Two active tracks whose queries converged on one person: the weaker ends (Trackformer's
    /// NMS over track queries); otherwise both live on and one of them is a false positive
    /// every step.
    fn end_duplicate_tracks(&mut self) {
        let tracks: Vec<&Track> = self.tracks().collect();
        let mut active: Vec<usize> = (0..tracks.len())
            .filter(|&i| tracks[i].status == TrackStatus::Active)
            .collect();
        active.sort_by(|&a, &b| tracks[b].score.total_cmp(&tracks[a].score));
        let mut kept: Vec<usize> = Vec::with_capacity(active.len());
        let mut ended = vec![false; tracks.len()];
        for i in active {
            let cylinder = &tracks[i].cylinder;
            let duplicate = kept
                .iter()
                .any(|&k| tracks[k].cylinder.ground_distance(cylinder) < self.config.nms_dist);
            if duplicate {
                ended[i] = true;
            } else {
                kept.push(i);
            }
        }
        let mut index = 0;
        self.tracks.retain(|_| {
            index += 1;
            !ended[index - 1]
        });
    }
}
