//! The classical baseline a user would otherwise pick: SORT in BEV. Detections are the object
//! queries above `det_thresh`, non-maximum suppressed on the ground; each track is a constant-
//! velocity Kalman filter; association is a Hungarian assignment on ground distance, gated by the
//! filter's own uncertainty (Mahalanobis) under a cap in metres. As in SORT, a new track is
//! tentative (not reported, ended by its first miss) until it has been detected `min_hits` times in
//! a row. As in ByteTrack, the tracks the confident detections leave unmatched get a second
//! Hungarian pass over the weak ones (above `track_thresh`): a person the model half-sees keeps the
//! track it has, but never starts one. As in DeepSORT, a detection that carries a look (its
//! colours, `sort-heatmap`) is also compared with the track's: the colour distance adds to the cost
//! and may gate the pair out. A track lost for longer than its prediction can be trusted (a person
//! who walked out of the area, or stood hidden) may still be re-identified by its look alone,
//! within `reid_patience` steps and as far as a person walks in that time. A confirmed track may
//! also be reported for a step or two after a miss, at its prediction (`report_coasting`): the
//! person is still there, the model missed them; for as long as it coasts where the BEV heatmap
//! at its prediction says someone stands (`coast_support`: two people closer than its peaks'
//! suppression share one peak). Weak detections may continue a track only within
//! `weak_match_dist` of its prediction, which after a long interval the gate alone exceeds.
//! Where a camera the timestep lacks would see, the BEV mean is over fewer views, which leave
//! more ghosts: a detection there starts a track only above `absent_view_thresh`.
mod assignment;
mod reid_cue;

use super::config::{LookConfig, SortConfig};
use super::kalman::GroundKalman;
use super::{Detection, Elapsed, GroundMaps, Track, TrackStatus};
use super::{Embedding, LearnedConfig};
use crate::appearance::Look;
use crate::geometry::Area;
use anyhow::Result;
use assignment::{assign, GATED_COST};
use reid_cue::ReidCue;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize)]
struct SortTrack {
    track: Track,
    filter: GroundKalman,
    /// Detections so far, while tentative; confirmed from `min_hits` on.
    hits: u32,
    /// The colours of the detections it took, most recent weighted most.
    look: Option<Look>,
    /// Likewise their embeddings.
    #[serde(default)]
    embedding: Option<Embedding>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SortTracker {
    config: SortConfig,
    /// `None`: detections carry no looks (the object queries), so none are compared.
    looks: Option<LookConfig>,
    /// `None`: detections carry no motion or embeddings (the object queries).
    #[serde(default)]
    learned: Option<LearnedConfig>,
    tracks: Vec<SortTrack>,
    next_id: u64,
}

/// Which tracks and which confident detections this step's passes matched, by index.
struct Matched {
    tracks: Vec<bool>,
    strong: Vec<bool>,
}

impl Matched {
    fn none(tracks: usize, strong: usize) -> Self {
        Self {
            tracks: vec![false; tracks],
            strong: vec![false; strong],
        }
    }
}

impl SortTracker {
    pub fn new(
        config: SortConfig,
        looks: Option<LookConfig>,
        learned: Option<LearnedConfig>,
    ) -> Self {
        Self {
            config,
            looks,
            learned,
            tracks: Vec::new(),
            next_id: 1,
        }
    }

    /// Whether its config reads the detections' looks; their motion or embeddings.
    pub fn reads_looks(&self) -> bool {
        self.looks.is_some_and(|looks| looks.is_active())
    }
    pub fn reads_motion(&self) -> bool {
        self.learned.is_some_and(|learned| learned.reads_motion())
    }
    pub fn reads_embeddings(&self) -> bool {
        self.learned
            .is_some_and(|learned| learned.reads_embeddings())
    }

    /// Whether its config reads the BEV heatmap; the cells of the cameras a timestep lacks.
    pub fn reads_maps(&self) -> (bool, bool) {
        let config = &self.config;
        (config.coast_support > 0.0, config.absent_view_thresh > 0.0)
    }

    /// Live confirmed tracks; `Active` ones were matched to a detection this step.
    pub fn tracks(&self) -> impl Iterator<Item = &Track> {
        self.tracks
            .iter()
            .filter(|t| t.hits >= self.config.min_hits)
            .map(|t| &t.track)
    }

    /// The score a detection must exceed to be associated at all.
    pub fn score_floor(&self) -> f64 {
        self.config.track_thresh.min(self.config.det_thresh)
    }

    /// The detections of one step: above `track_thresh` (or `det_thresh`, if lower),
    /// strongest first, none within `nms_dist` of a stronger one.
    fn detections<'a>(&self, detections: &'a [Detection]) -> Vec<&'a Detection> {
        let floor = self.score_floor();
        let mut candidates: Vec<&Detection> = detections
            .iter()
            .filter(|o| o.score > floor && o.cylinder.is_finite())
            .collect();
        candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
        let mut kept: Vec<&Detection> = Vec::with_capacity(candidates.len());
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
    /// `look_weight` times the colour distance, gated by `gate_chi2`, `reach` (metres) and
    /// `look_gate`: the matched (track, detection) index pairs.
    fn associate(
        &self,
        tracks: &[usize],
        detections: &[&Detection],
        reach: f64,
    ) -> Result<Vec<(usize, usize)>> {
        let (rows, cols) = (tracks.len(), detections.len());
        if rows == 0 || cols == 0 {
            return Ok(Vec::new());
        }
        let mut cost = vec![GATED_COST; rows * cols];
        for (i, &t) in tracks.iter().enumerate() {
            let track = &self.tracks[t];
            let mahalanobis_squared = track.filter.mahalanobis_squared();
            for (j, d) in detections.iter().enumerate() {
                let (x, y) = (d.cylinder.x, d.cylinder.y);
                let dist = self.ground_distance(track, d);
                let (colour_cost, colour_gated) = match (&self.looks, &track.look, &d.look) {
                    (Some(looks), Some(mine), Some(seen)) => {
                        let colour = mine.distance(seen);
                        (looks.look_weight * colour, colour > looks.look_gate)
                    }
                    _ => (0.0, false),
                };
                let (identity_cost, identity_gated) =
                    match (&self.learned, &track.embedding, &d.embedding) {
                        (Some(learned), Some(mine), Some(seen)) => {
                            let distance = mine.distance(seen);
                            (
                                learned.embedding_weight * distance,
                                distance > learned.embedding_gate,
                            )
                        }
                        _ => (0.0, false),
                    };
                if dist <= reach
                    && mahalanobis_squared(x, y) <= self.config.gate_chi2
                    && !colour_gated
                    && !identity_gated
                {
                    cost[i * cols + j] = dist + colour_cost + identity_cost;
                }
            }
        }
        assign(tracks, cols, cost)
    }

    /// A detection's ground distance from a track: from the track's Kalman prediction, and
    /// for a track detected the step before also from where it was then to where the motion
    /// head says the detection was (`motion_weight`).
    fn ground_distance(&self, track: &SortTrack, d: &Detection) -> f64 {
        let (px, py) = track.filter.position();
        let predicted = (px - d.cylinder.x).hypot(py - d.cylinder.y);
        let weight = self.learned.map_or(0.0, |learned| learned.motion_weight);
        match d.previous {
            Some([x, y]) if weight > 0.0 && track.track.status == TrackStatus::Active => {
                let moved = (track.track.cylinder.x - x).hypot(track.track.cylinder.y - y);
                (1.0 - weight) * predicted + weight * moved
            }
            _ => predicted,
        }
    }

    /// Re-identification: the unseen `tracks` against the confident `detections` of
    /// `unclaimed` (those no track took), by appearance alone (`cue`), gated by its gate and
    /// by how far a person walks at its speed since the track was last seen (at least
    /// `match_dist`); the matched (track, detection) index pairs. A track or detection
    /// without the cue's appearance is never re-identified.
    fn reidentify(
        &self,
        cue: ReidCue,
        tracks: &[usize],
        detections: &[&Detection],
        unclaimed: &[usize],
        elapsed: Elapsed,
    ) -> Result<Vec<(usize, usize)>> {
        let cols = unclaimed.len();
        let (_, gate, speed) = cue.rule();
        let mut cost = vec![GATED_COST; tracks.len() * cols];
        for (i, &t) in tracks.iter().enumerate() {
            let track = &self.tracks[t];
            let unseen_steps = f64::from(track.track.inactive_steps) + elapsed.steps();
            let walked = speed * self.config.dt * unseen_steps;
            let reach = self.config.match_dist.max(walked);
            for (j, d) in unclaimed.iter().map(|&d| detections[d]).enumerate() {
                let Some(distance) = cue.distance(track, d) else {
                    continue;
                };
                // The track's cylinder is where it was last seen or, while its coasting was
                // reported, last predicted: unseen tracks keep it.
                let dist = track.track.cylinder.ground_distance(&d.cylinder);
                if dist <= reach && distance <= gate {
                    cost[i * cols + j] = distance;
                }
            }
        }
        let pairs = assign(tracks, cols, cost)?;
        Ok(pairs.into_iter().map(|(t, c)| (t, unclaimed[c])).collect())
    }

    /// What re-identifies unseen tracks: the embeddings when their patience is set, else the
    /// looks when theirs is; `None` when neither.
    fn reid_cue(&self) -> Option<ReidCue> {
        if let Some(learned) = self.learned.filter(|l| l.embedding_reid_patience > 0) {
            return Some(ReidCue::Embeddings(learned));
        }
        self.looks
            .filter(|looks| looks.reid_patience > 0)
            .map(ReidCue::Looks)
    }

    /// One step's detections of a ground area, `elapsed` after the step before: the weak ones
    /// within `edge_margin` of its edge are dropped, then `update`; tracks coast reported
    /// (`report_coasting`, or on `maps.heat` for `coast_support`) only while predicted that far
    /// inside it, and detections start tracks past `absent_view_thresh` where
    /// `maps.absent_views` says so. The filters predict over the whole interval, and unseen
    /// tracks count its whole steps against their patience.
    pub fn update_in_area(
        &mut self,
        detections: &[Detection],
        area: Area,
        elapsed: Elapsed,
        maps: GroundMaps<'_>,
    ) -> Result<()> {
        let margin = self.config.edge_margin;
        if margin <= 0.0 {
            return self.step(detections, Some(area), maps, elapsed);
        }
        let kept: Vec<Detection> = detections
            .iter()
            .filter(|d| {
                d.score > self.config.det_thresh
                    || area.inside_by(d.cylinder.x, d.cylinder.y) >= margin
            })
            .cloned()
            .collect();
        self.step(&kept, Some(area), maps, elapsed)
    }

    /// One step's detections: continues, re-identifies, starts and ends tracks.
    pub fn update(&mut self, detections: &[Detection]) -> Result<()> {
        self.step(detections, None, GroundMaps::default(), Elapsed::ONE_STEP)
    }

    /// `update`, `elapsed` after the step before, with coasting tracks reported only inside
    /// `area` (when given).
    fn step(
        &mut self,
        detections: &[Detection],
        area: Option<Area>,
        maps: GroundMaps<'_>,
        elapsed: Elapsed,
    ) -> Result<()> {
        let (strong, weak): (Vec<&Detection>, Vec<&Detection>) = self
            .detections(detections)
            .into_iter()
            .partition(|d| d.score > self.config.det_thresh);
        for t in &mut self.tracks {
            t.filter.predict(elapsed.seconds(self.config.dt));
        }
        let mut matched = self.follow(&strong, &weak)?;
        self.reidentify_unseen(&strong, &mut matched, elapsed)?;
        self.miss(&matched.tracks, area, maps, elapsed);
        self.end_lost();
        for (d, _) in strong.iter().zip(&matched.strong).filter(|(_, m)| !**m) {
            let absent_view = maps.absent_view(d.cylinder.x, d.cylinder.y);
            if d.score > self.config.birth_thresh(absent_view) {
                self.start(d);
            }
        }
        Ok(())
    }

    /// The passes on position: the confident detections against every track still coasting,
    /// then (ByteTrack's second pass) the weak ones against the tracks seen the step before
    /// that the first left unmatched. Each matched track takes its detection.
    fn follow(&mut self, strong: &[&Detection], weak: &[&Detection]) -> Result<Matched> {
        // Tracks unseen for longer than they coast are only re-identified, never predicted.
        let patience = self.config.inactive_patience;
        let coasting: Vec<usize> = (0..self.tracks.len())
            .filter(|&t| self.tracks[t].track.inactive_steps <= patience)
            .collect();
        let first = self.associate(&coasting, strong, self.config.match_dist)?;
        let mut matched = Matched::none(self.tracks.len(), strong.len());
        for &(t, d) in &first {
            matched.tracks[t] = true;
            matched.strong[d] = true;
        }
        // Only tracks seen the step before, so a weak detection cannot revive a coasting
        // track somewhere it may never have been.
        let followed: Vec<usize> = coasting
            .into_iter()
            .filter(|&t| !matched.tracks[t] && self.tracks[t].track.status == TrackStatus::Active)
            .collect();
        let second = self.associate(&followed, weak, self.config.weak_reach())?;
        for (t, d) in first
            .iter()
            .map(|&(t, d)| (t, strong[d]))
            .chain(second.iter().map(|&(t, d)| (t, weak[d])))
        {
            matched.tracks[t] = true;
            self.continue_track(t, d);
        }
        Ok(matched)
    }

    /// The pass on looks (`reid_patience`): the unseen tracks against the confident detections
    /// no track took. Each re-identified track takes its detection.
    fn reidentify_unseen(
        &mut self,
        strong: &[&Detection],
        matched: &mut Matched,
        elapsed: Elapsed,
    ) -> Result<()> {
        let Some(cue) = self.reid_cue() else {
            return Ok(());
        };
        // Inactive tracks are confirmed ones: a tentative track ends at its first miss.
        let unseen: Vec<usize> = (0..self.tracks.len())
            .filter(|&t| !matched.tracks[t] && self.tracks[t].track.status != TrackStatus::Active)
            .collect();
        let unclaimed: Vec<usize> = (0..strong.len()).filter(|&d| !matched.strong[d]).collect();
        for (t, d) in self.reidentify(cue, &unseen, strong, &unclaimed, elapsed)? {
            matched.tracks[t] = true;
            matched.strong[d] = true;
            self.revive(t, strong[d]);
        }
        Ok(())
    }

    /// Every track no pass matched (`matched[t]` false) missed this step, `elapsed` long: it
    /// coasts, and a confirmed one is reported at its prediction for `report_coasting` steps
    /// (as long as it coasts while that stands on `coast_support` heat) while that lies
    /// inside `area` (when given) by `edge_margin`.
    fn miss(&mut self, matched: &[bool], area: Option<Area>, maps: GroundMaps, elapsed: Elapsed) {
        let min_hits = self.config.min_hits;
        let patience = self.config.inactive_patience;
        let (report, margin) = (self.config.report_coasting, self.config.edge_margin);
        let support = self.config.coast_support;
        for (t, matched) in self.tracks.iter_mut().zip(matched) {
            if *matched {
                continue;
            }
            t.track.inactive_steps = t.track.inactive_steps.saturating_add(elapsed.whole_steps());
            t.track.status = TrackStatus::Inactive;
            let (x, y) = t.filter.position();
            let supported = support > 0.0 && maps.heat.is_some_and(|heat| heat.at(x, y) >= support);
            let reported_for = if supported {
                patience
            } else {
                report.min(patience)
            };
            if t.hits < min_hits || t.track.inactive_steps > reported_for {
                continue;
            }
            if area.is_none_or(|a| a.inside_by(x, y) >= margin) {
                t.track.cylinder.x = x;
                t.track.cylinder.y = y;
                t.track.status = TrackStatus::Predicted;
            }
        }
    }

    /// Ends the tracks unseen for longer than they may coast or be re-identified, and the
    /// tentative tracks that missed.
    fn end_lost(&mut self) {
        let min_hits = self.config.min_hits;
        let reid_patience = self.reid_cue().map_or(0, |cue| cue.rule().0);
        let kept_for = self.config.inactive_patience.max(reid_patience);
        self.tracks.retain(|t| {
            let tentative_missed = t.hits < min_hits && t.track.inactive_steps > 0;
            t.track.inactive_steps <= kept_for && !tentative_missed
        });
    }

    /// A new track at confident detection `d`, which no track took.
    fn start(&mut self, d: &Detection) {
        let filter = self.filter_at(d);
        // Ids are given on confirmation, so tentative tracks that die use none up.
        let confirmed = self.config.min_hits <= 1;
        self.tracks.push(SortTrack {
            track: Track {
                id: if confirmed { self.next_id } else { 0 },
                status: TrackStatus::Active,
                score: d.score,
                cylinder: d.cylinder,
                inactive_steps: 0,
            },
            filter,
            hits: 1,
            look: d.look,
            embedding: d.embedding.clone(),
        });
        if confirmed {
            self.next_id += 1;
        }
    }

    /// A new filter at detection `d`, its velocity unknown.
    fn filter_at(&self, d: &Detection) -> GroundKalman {
        GroundKalman::new(
            d.cylinder.x,
            d.cylinder.y,
            self.config.accel_std,
            self.config.measure_std,
        )
    }

    /// Track `t` takes detection `d` through its filter.
    fn continue_track(&mut self, t: usize, d: &Detection) {
        self.tracks[t].filter.update(d.cylinder.x, d.cylinder.y);
        self.take(t, d);
    }

    /// Re-identified track `t` takes detection `d` with a new filter: its old velocity says
    /// nothing about where it went meanwhile.
    fn revive(&mut self, t: usize, d: &Detection) {
        self.tracks[t].filter = self.filter_at(d);
        self.take(t, d);
    }

    /// Track `t` has taken detection `d`: its cylinder and score (the filter predicts and
    /// gates only: its smoothed position lags a walker's turns, which the camera boxes show);
    /// a tentative track counts a hit and gets its id on confirmation.
    fn take(&mut self, t: usize, d: &Detection) {
        let min_hits = self.config.min_hits;
        let t = &mut self.tracks[t];
        t.track.cylinder = d.cylinder;
        t.track.score = d.score;
        t.track.status = TrackStatus::Active;
        t.track.inactive_steps = 0;
        match (&mut t.look, &d.look) {
            (Some(mine), Some(seen)) => mine.follow(seen),
            (mine @ None, seen) => *mine = *seen,
            (Some(_), None) => {}
        }
        match (&mut t.embedding, &d.embedding) {
            (Some(mine), Some(seen)) => mine.follow(seen),
            (mine @ None, seen) => mine.clone_from(seen),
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
