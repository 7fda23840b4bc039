//! Trackformer's state machine on the ground plane (docs/design.md §9). Per timestep the model
//! scores every track query (active and inactive tracks) and every object query; this file
//! decides which tracks stay, which sleep, which wake up, and which detections start new ids.
use crate::appearance::Look;
use crate::geometry::Cylinder;
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerConfig {
    /// An active track stays active while its score is above this (SORT: a detection above
    /// this may continue a track seen the step before).
    pub track_thresh: f64,
    /// An object query above this starts a new track.
    pub det_thresh: f64,
    /// An inactive track whose score passes this is revived under its old id.
    pub reid_thresh: f64,
    /// Steps an inactive track is kept before it is dropped (SORT kinds: how long a track
    /// coasts on its prediction).
    pub inactive_patience: u32,
    /// A new detection closer than this (metres) to a kept track is a duplicate.
    pub nms_dist: f64,
    /// SORT kinds: consecutive detections before a new track is reported (1: at once).
    pub min_hits: u32,
    /// SORT kinds: the farthest (metres) a detection may be from a track's predicted position
    /// and still continue it; the cap on the filter's own (Mahalanobis) gate.
    pub match_dist: f64,
    /// `sort-heatmap`: metres of association cost per unit of colour distance between a
    /// track's look and a detection's (0: position alone decides).
    pub look_weight: f64,
    /// `sort-heatmap`: the largest colour distance at which a detection may continue a track
    /// (colour distances never exceed √6 ≈ 2.45, so 2.5 never binds).
    pub look_gate: f64,
    /// `sort-heatmap`: steps after its last detection during which an unseen track may be
    /// re-identified by its look (within `reid_gate`) as far away as a person walks in that
    /// time (0: never).
    pub reid_patience: u32,
    /// `sort-heatmap`: the largest colour distance at which an unseen track is re-identified.
    pub reid_gate: f64,
}

impl Default for TrackerConfig {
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

impl TrackerConfig {
    /// This config with the given thresholds replaced (from a command line or a serve
    /// config), validated.
    pub fn with_overrides(
        mut self,
        det_thresh: Option<f64>,
        track_thresh: Option<f64>,
        reid_thresh: Option<f64>,
    ) -> Result<Self> {
        self.det_thresh = det_thresh.unwrap_or(self.det_thresh);
        self.track_thresh = track_thresh.unwrap_or(self.track_thresh);
        self.reid_thresh = reid_thresh.unwrap_or(self.reid_thresh);
        self.validate()?;
        Ok(self)
    }

    pub fn validate(&self) -> Result<()> {
        for (field, value) in [
            ("track_thresh", self.track_thresh),
            ("det_thresh", self.det_thresh),
            ("reid_thresh", self.reid_thresh),
        ] {
            if !(0.0..=1.0).contains(&value) {
                bail!("tracker field `{field}`: must be in [0, 1], got {value}");
            }
        }
        if !(self.nms_dist.is_finite() && self.nms_dist >= 0.0) {
            bail!("tracker field `nms_dist`: must be a non-negative distance in metres");
        }
        if !(self.match_dist.is_finite() && self.match_dist > 0.0) {
            bail!("tracker field `match_dist`: must be a positive distance in metres");
        }
        if !(self.look_weight.is_finite() && self.look_weight >= 0.0) {
            bail!("tracker field `look_weight`: must be a non-negative cost in metres");
        }
        if !(self.look_gate.is_finite() && self.look_gate > 0.0) {
            bail!("tracker field `look_gate`: must be a positive colour distance");
        }
        if !(self.reid_gate.is_finite() && self.reid_gate > 0.0) {
            bail!("tracker field `reid_gate`: must be a positive colour distance");
        }
        if self.min_hits == 0 {
            bail!("tracker field `min_hits`: must be at least 1");
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrackStatus {
    Active,
    Inactive,
}

/// What the model said about one query this step.
#[derive(Debug, Clone, PartialEq)]
pub struct QueryOutput {
    /// p(person), from a softmax over the two class logits.
    pub score: f64,
    pub cylinder: Cylinder,
    /// The query's final decoder embedding: the track query of the next step.
    pub embedding: Vec<f32>,
    /// `sort-heatmap`: the person's colours in the images, when a camera shows them.
    pub look: Option<Look>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Track {
    pub id: u64,
    pub status: TrackStatus,
    pub score: f64,
    pub cylinder: Cylinder,
    pub embedding: Vec<f32>,
    /// Consecutive steps spent inactive.
    pub inactive_steps: u32,
    /// Timestep index the track was last active at.
    pub last_active_step: u64,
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
    config: TrackerConfig,
    tracks: Vec<Track>,
    next_id: u64,
    steps: u64,
}

impl Tracker {
    pub fn new(config: TrackerConfig) -> Self {
        Self {
            config,
            tracks: Vec::new(),
            next_id: 1,
            steps: 0,
        }
    }

    /// Every live track, active and inactive, in the order their queries are fed.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    pub fn active_tracks(&self) -> impl Iterator<Item = &Track> {
        self.tracks
            .iter()
            .filter(|t| t.status == TrackStatus::Active)
    }

    /// The track queries of the next step, one per entry of `tracks()`, in that order.
    pub fn track_queries(&self) -> Vec<TrackQuery<'_>> {
        self.tracks
            .iter()
            .map(|t| TrackQuery {
                track_id: t.id,
                embedding: &t.embedding,
                cylinder: t.cylinder,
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
        if track_outputs.len() != self.tracks.len() {
            bail!(
                "tracker got {} track outputs for {} track queries",
                track_outputs.len(),
                self.tracks.len()
            );
        }
        let step = self.steps;
        self.steps += 1;
        let config = self.config;
        for (track, out) in self.tracks.iter_mut().zip(track_outputs) {
            let threshold = match track.status {
                TrackStatus::Active => config.track_thresh,
                TrackStatus::Inactive => config.reid_thresh,
            };
            if out.score > threshold {
                track.status = TrackStatus::Active;
                track.score = out.score;
                track.cylinder = out.cylinder;
                track.embedding.clone_from(&out.embedding);
                track.inactive_steps = 0;
                track.last_active_step = step;
            } else {
                // A sleeping track keeps its last confident state, which re-identification
                // compares against, but its score follows the model.
                track.score = out.score;
                if track.status == TrackStatus::Inactive {
                    track.inactive_steps += 1;
                }
                track.status = TrackStatus::Inactive;
            }
        }
        self.tracks.retain(|t| {
            t.status == TrackStatus::Active || t.inactive_steps < config.inactive_patience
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
            self.tracks.push(Track {
                id: self.next_id,
                status: TrackStatus::Active,
                score: detection.score,
                cylinder: detection.cylinder,
                embedding: detection.embedding.clone(),
                inactive_steps: 0,
                last_active_step: step,
            });
            self.next_id += 1;
        }
        Ok(())
    }

    /// Two active tracks whose queries converged on one person: the weaker ends (Trackformer's
    /// NMS over track queries); otherwise both live on and one of them is a false positive
    /// every step.
    fn end_duplicate_tracks(&mut self) {
        let mut active: Vec<usize> = (0..self.tracks.len())
            .filter(|&i| self.tracks[i].status == TrackStatus::Active)
            .collect();
        active.sort_by(|&a, &b| self.tracks[b].score.total_cmp(&self.tracks[a].score));
        let mut kept: Vec<usize> = Vec::with_capacity(active.len());
        let mut ended = vec![false; self.tracks.len()];
        for i in active {
            let cylinder = &self.tracks[i].cylinder;
            let duplicate = kept
                .iter()
                .any(|&k| self.tracks[k].cylinder.ground_distance(cylinder) < self.config.nms_dist);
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
