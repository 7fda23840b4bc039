//! The classical baseline a user would otherwise pick: SORT in BEV. Detections are the object
//! queries above `det_thresh`, non-maximum suppressed on the ground; each track is a
//! constant-velocity Kalman filter; association is a Hungarian assignment on ground distance,
//! gated by the filter's own uncertainty (Mahalanobis) under a cap in metres. As in SORT, a
//! new track is tentative (not reported, ended by its first miss) until it has been detected
//! `min_hits` times in a row. As in ByteTrack, the tracks the confident detections leave
//! unmatched get a second Hungarian pass over the weak ones (above `low_thresh`): a person
//! the model half-sees keeps the track it has, but never starts one. As in DeepSORT, a
//! detection that carries a look (its colours, `sort-heatmap`) is also compared with the
//! track's: the colour distance adds to the cost and may gate the pair out. A track lost
//! for longer than its prediction can be trusted (a person who walked out of the area, or
//! stood hidden) may still be re-identified by its look alone, within `reid_patience` steps
//! and as far as a person walks in that time.
use super::kalman::GroundKalman;
use super::{QueryOutput, Track, TrackStatus};
use crate::appearance::Look;
use anyhow::Result;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SortConfig {
    /// A detection above this may start a track.
    pub det_thresh: f64,
    /// A detection above this (and not above `det_thresh`) may only continue a track that
    /// was detected the step before; at or above `det_thresh` there is no second pass.
    pub low_thresh: f64,
    /// Of two detections closer than this on the ground (metres), the weaker is dropped.
    pub nms_dist: f64,
    /// Consecutive detections before a new track is reported.
    pub min_hits: u32,
    /// Largest detection-to-prediction distance that may be associated, metres: the cap on
    /// the Mahalanobis gate, which alone would reach far for a track seen once.
    pub max_dist: f64,
    /// Largest squared Mahalanobis distance from the predicted position that may be
    /// associated (χ², 2 degrees of freedom: 9.21 is its 99 % quantile). A track whose
    /// filter is sure of it gates near 1 m; a new or coasting one, whose velocity is
    /// uncertain, up to `max_dist`.
    pub gate_chi2: f64,
    /// Steps a track coasts on its prediction without a detection before it is dropped.
    pub max_age: u32,
    /// Time between timesteps, seconds (WILDTRACK: 0.5).
    pub dt: f64,
    pub accel_std: f64,
    pub measure_std: f64,
    /// Metres of cost per unit of colour distance between a track's look and a detection's.
    pub look_weight: f64,
    /// Largest colour distance that may be associated (2.5 or more never binds).
    pub look_gate: f64,
    /// Steps after its last detection during which an unseen track may be re-identified by
    /// its look, wherever it went (0: never; only tracks and detections with looks).
    pub reid_patience: u32,
    /// Largest colour distance at which a track is re-identified: tighter than `look_gate`,
    /// since position no longer narrows the choice.
    pub reid_gate: f64,
    /// The fastest a person is taken to walk, m/s: how far from where a track was last seen
    /// it may be re-identified.
    pub reid_speed: f64,
}

impl Default for SortConfig {
    fn default() -> Self {
        Self {
            det_thresh: 0.5,
            low_thresh: 1.0,
            nms_dist: 0.3,
            min_hits: 2,
            max_dist: 2.0,
            gate_chi2: 9.21,
            max_age: 3,
            dt: 0.5,
            accel_std: 1.0,
            measure_std: 0.15,
            look_weight: 0.0,
            look_gate: 2.5,
            reid_patience: 0,
            reid_gate: 0.15,
            reid_speed: 2.0,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct SortTrack {
    track: Track,
    filter: GroundKalman,
    /// Detections so far, while tentative; confirmed from `min_hits` on.
    hits: u32,
    /// The colours of the detections it took, most recent weighted most.
    look: Option<Look>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SortTracker {
    config: SortConfig,
    tracks: Vec<SortTrack>,
    next_id: u64,
    steps: u64,
}

/// Cost of a pair beyond the gate: large enough that no gated pair is ever preferred.
const GATED_COST: f64 = 1e6;

/// Hungarian assignment on `cost` (rows `tracks`, `cols` columns, row-major): the pairs
/// under the gate, as (track, column) indices.
fn assign(tracks: &[usize], cols: usize, cost: Vec<f64>) -> Result<Vec<(usize, usize)>> {
    if tracks.is_empty() || cols == 0 {
        return Ok(Vec::new());
    }
    let (row_ids, col_ids) = lsap::solve(tracks.len(), cols, &cost, false)
        .map_err(|e| anyhow::anyhow!("assignment failed: {e:?}"))?;
    Ok(row_ids
        .into_iter()
        .zip(col_ids)
        .filter(|&(i, j)| cost[i * cols + j] < GATED_COST)
        .map(|(i, j)| (tracks[i], j))
        .collect())
}

impl SortTracker {
    pub fn new(config: SortConfig) -> Self {
        Self {
            config,
            tracks: Vec::new(),
            next_id: 1,
            steps: 0,
        }
    }

    /// Live confirmed tracks; `Active` ones were matched to a detection this step.
    pub fn tracks(&self) -> impl Iterator<Item = &Track> {
        self.tracks
            .iter()
            .filter(|t| t.hits >= self.config.min_hits)
            .map(|t| &t.track)
    }

    /// The detections of one step: above `low_thresh` (or `det_thresh`, if lower), strongest
    /// first, none within `nms_dist` of a stronger one.
    fn detections<'a>(&self, object_outputs: &'a [QueryOutput]) -> Vec<&'a QueryOutput> {
        let floor = self.config.low_thresh.min(self.config.det_thresh);
        let mut candidates: Vec<&QueryOutput> = object_outputs
            .iter()
            .filter(|o| o.score > floor && o.cylinder.is_finite())
            .collect();
        candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
        let mut kept: Vec<&QueryOutput> = Vec::with_capacity(candidates.len());
        for candidate in candidates {
            let duplicate = kept
                .iter()
                .any(|k| k.cylinder.ground_distance(&candidate.cylinder) < self.config.nms_dist);
            if !duplicate {
                kept.push(candidate);
            }
        }
        kept
    }

    /// Hungarian assignment of `tracks` to `detections` on predicted ground distance plus
    /// `look_weight` times the colour distance, gated by `gate_chi2`, `max_dist` and
    /// `look_gate`: the matched (track, detection) index pairs.
    fn associate(
        &self,
        tracks: &[usize],
        detections: &[&QueryOutput],
    ) -> Result<Vec<(usize, usize)>> {
        let (rows, cols) = (tracks.len(), detections.len());
        if rows == 0 || cols == 0 {
            return Ok(Vec::new());
        }
        let mut cost = vec![GATED_COST; rows * cols];
        for (i, &t) in tracks.iter().enumerate() {
            let track = &self.tracks[t];
            let (px, py) = track.filter.position();
            let mahalanobis_squared = track.filter.mahalanobis_squared();
            for (j, d) in detections.iter().enumerate() {
                let (x, y) = (d.cylinder.x, d.cylinder.y);
                let dist = (px - x).hypot(py - y);
                let colour = match (&track.look, &d.look) {
                    (Some(mine), Some(seen)) => mine.distance(seen),
                    _ => 0.0,
                };
                if dist <= self.config.max_dist
                    && mahalanobis_squared(x, y) <= self.config.gate_chi2
                    && colour <= self.config.look_gate
                {
                    cost[i * cols + j] = dist + self.config.look_weight * colour;
                }
            }
        }
        assign(tracks, cols, cost)
    }

    /// Re-identification: the unseen `tracks` against the confident `detections` no track
    /// took, by colour distance alone, gated by `reid_gate` and by how far a person walks at
    /// `reid_speed` since the track was last seen (at least `max_dist`); the matched (track,
    /// detection) index pairs. A track or detection without a look is never re-identified.
    fn reidentify(
        &self,
        tracks: &[usize],
        detections: &[&QueryOutput],
    ) -> Result<Vec<(usize, usize)>> {
        let cols = detections.len();
        let mut cost = vec![GATED_COST; tracks.len() * cols];
        for (i, &t) in tracks.iter().enumerate() {
            let track = &self.tracks[t];
            let Some(mine) = &track.look else { continue };
            let unseen_steps = f64::from(track.track.inactive_steps + 1);
            let walked = self.config.reid_speed * self.config.dt * unseen_steps;
            let reach = self.config.max_dist.max(walked);
            for (j, d) in detections.iter().enumerate() {
                let Some(seen) = &d.look else { continue };
                let colour = mine.distance(seen);
                // The track's cylinder is where it was last seen: unseen tracks keep it.
                let dist = track.track.cylinder.ground_distance(&d.cylinder);
                if dist <= reach && colour <= self.config.reid_gate {
                    cost[i * cols + j] = colour;
                }
            }
        }
        assign(tracks, cols, cost)
    }

    pub fn update(&mut self, object_outputs: &[QueryOutput]) -> Result<()> {
        let step = self.steps;
        self.steps += 1;
        let (strong, weak): (Vec<&QueryOutput>, Vec<&QueryOutput>) = self
            .detections(object_outputs)
            .into_iter()
            .partition(|d| d.score > self.config.det_thresh);
        for t in &mut self.tracks {
            t.filter.predict(self.config.dt);
        }
        // Tracks unseen for longer than they coast are only re-identified, never predicted.
        let max_age = self.config.max_age;
        let coasting: Vec<usize> = (0..self.tracks.len())
            .filter(|&t| self.tracks[t].track.inactive_steps <= max_age)
            .collect();
        let first = self.associate(&coasting, &strong)?;
        let mut matched_track = vec![false; self.tracks.len()];
        let mut matched_strong = vec![false; strong.len()];
        for &(t, d) in &first {
            matched_track[t] = true;
            matched_strong[d] = true;
        }
        // ByteTrack's second pass: only tracks seen the step before, so a weak detection
        // cannot revive a coasting track somewhere it may never have been.
        let followed: Vec<usize> = coasting
            .into_iter()
            .filter(|&t| !matched_track[t] && self.tracks[t].track.status == TrackStatus::Active)
            .collect();
        let second = self.associate(&followed, &weak)?;
        for (t, d) in first
            .iter()
            .map(|&(t, d)| (t, strong[d]))
            .chain(second.iter().map(|&(t, d)| (t, weak[d])))
        {
            matched_track[t] = true;
            self.continue_track(t, d, step);
        }
        if self.config.reid_patience > 0 {
            // Inactive tracks are confirmed ones: a tentative track ends at its first miss.
            let unseen: Vec<usize> = (0..self.tracks.len())
                .filter(|&t| {
                    !matched_track[t] && self.tracks[t].track.status == TrackStatus::Inactive
                })
                .collect();
            let unclaimed: Vec<usize> = (0..strong.len()).filter(|&d| !matched_strong[d]).collect();
            let claims: Vec<&QueryOutput> = unclaimed.iter().map(|&d| strong[d]).collect();
            for (t, c) in self.reidentify(&unseen, &claims)? {
                matched_track[t] = true;
                matched_strong[unclaimed[c]] = true;
                self.revive(t, claims[c], step);
            }
        }
        for (t, matched) in self.tracks.iter_mut().zip(&matched_track) {
            if !matched {
                t.track.status = TrackStatus::Inactive;
                t.track.inactive_steps += 1;
            }
        }
        let SortConfig {
            min_hits,
            reid_patience,
            ..
        } = self.config;
        self.tracks.retain(|t| {
            let tentative_missed = t.hits < min_hits && t.track.inactive_steps > 0;
            t.track.inactive_steps <= max_age.max(reid_patience) && !tentative_missed
        });
        for (d, _) in strong.iter().zip(&matched_strong).filter(|(_, m)| !**m) {
            let filter = self.filter_at(d);
            // Ids are given on confirmation, so tentative tracks that die use none up.
            let confirmed = self.config.min_hits <= 1;
            self.tracks.push(SortTrack {
                track: Track {
                    id: if confirmed { self.next_id } else { 0 },
                    status: TrackStatus::Active,
                    score: d.score,
                    cylinder: d.cylinder,
                    embedding: Vec::new(),
                    inactive_steps: 0,
                    last_active_step: step,
                },
                filter,
                hits: 1,
                look: d.look,
            });
            if confirmed {
                self.next_id += 1;
            }
        }
        Ok(())
    }

    /// A new filter at detection `d`, its velocity unknown.
    fn filter_at(&self, d: &QueryOutput) -> GroundKalman {
        GroundKalman::new(
            d.cylinder.x,
            d.cylinder.y,
            self.config.accel_std,
            self.config.measure_std,
        )
    }

    /// Track `t` takes detection `d` at `step` through its filter.
    fn continue_track(&mut self, t: usize, d: &QueryOutput, step: u64) {
        self.tracks[t].filter.update(d.cylinder.x, d.cylinder.y);
        self.take(t, d, step);
    }

    /// Re-identified track `t` takes detection `d` at `step` with a new filter: its old
    /// velocity says nothing about where it went meanwhile.
    fn revive(&mut self, t: usize, d: &QueryOutput, step: u64) {
        self.tracks[t].filter = self.filter_at(d);
        self.take(t, d, step);
    }

    /// Track `t` has taken detection `d` at `step`: the filter's position, the detection's
    /// size and score; a tentative track counts a hit and gets its id on confirmation.
    fn take(&mut self, t: usize, d: &QueryOutput, step: u64) {
        let min_hits = self.config.min_hits;
        let t = &mut self.tracks[t];
        let (x, y) = t.filter.position();
        t.track.cylinder = crate::geometry::Cylinder { x, y, ..d.cylinder };
        t.track.score = d.score;
        t.track.status = TrackStatus::Active;
        t.track.inactive_steps = 0;
        t.track.last_active_step = step;
        match (&mut t.look, &d.look) {
            (Some(mine), Some(seen)) => mine.follow(seen),
            (mine @ None, seen) => *mine = *seen,
            (Some(_), None) => {}
        }
        if t.hits < min_hits {
            t.hits += 1;
            if t.hits == min_hits {
                t.track.id = self.next_id;
                self.next_id += 1;
            }
        }
    }
}
