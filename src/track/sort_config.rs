//! SORT's knobs (`sort` and `sort-heatmap`): thresholds, the Kalman filter, the gates, and
//! when a missed track is still reported.
use super::config::{check_distance, check_probability, Knob};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// SORT's knobs, on any detections. The names of the thresholds, the patience and the gate
/// are those `mcmot tune` and the checkpoint use for every kind.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SortConfig {
    /// A detection above this may start a track.
    pub det_thresh: f64,
    /// A detection above this (and not above `det_thresh`) may only continue a track that
    /// was detected the step before (ByteTrack's weak detections); at or above `det_thresh`
    /// there is no second pass.
    pub track_thresh: f64,
    /// Of two detections closer than this on the ground (metres), the weaker is dropped.
    pub nms_dist: f64,
    /// Consecutive detections before a new track is reported (1: at once).
    pub min_hits: u32,
    /// Largest detection-to-prediction distance that may be associated, metres: the cap on
    /// the Mahalanobis gate, which alone would reach far for a track seen once.
    pub match_dist: f64,
    /// The same cap for the weak detections of the second pass, when lower (0: `match_dist`).
    /// A weak detection is as likely a neighbour's shadow as the track's person, and after a
    /// long interval the filter's gate alone reaches metres.
    pub weak_match_dist: f64,
    /// Steps a track coasts on its prediction without a detection before it is dropped.
    pub inactive_patience: u32,
    /// Largest squared Mahalanobis distance from the predicted position that may be
    /// associated (χ², 2 degrees of freedom: 9.21 is its 99 % quantile). A track whose
    /// filter is sure of it gates near 1 m; a new or coasting one, whose velocity is
    /// uncertain, up to `match_dist`.
    pub gate_chi2: f64,
    /// Time between timesteps, seconds (WILDTRACK: 0.5).
    pub dt: f64,
    /// The filter's process noise (m/s²) and detection noise (m).
    pub accel_std: f64,
    pub measure_std: f64,
    /// Weak detections closer than this to the ground area's edge (metres) continue no
    /// track: there they are mostly people on their way out, whom nobody annotates
    /// (0: off).
    pub edge_margin: f64,
    /// Steps a confirmed track that missed its detection is still reported, at its filter's
    /// prediction and with status `predicted`, while that lies inside the area by
    /// `edge_margin`: a person the model misses for a step or two is still there (0: only
    /// detected tracks are reported).
    pub report_coasting: u32,
    /// A confirmed track that missed its detection is reported at its prediction for as long
    /// as it coasts (`inactive_patience`), not `report_coasting` steps only, while the BEV
    /// heatmap there is at least this: a person merged into a neighbour's peak (0: off).
    pub coast_support: f64,
    /// A detection where a camera the timestep lacks would see may start a track only above
    /// this (0: `det_thresh`): there the BEV mean is over fewer views, and fewer views leave
    /// more ghosts. It still continues tracks as any detection does.
    pub absent_view_thresh: f64,
}

impl Default for SortConfig {
    fn default() -> Self {
        Self {
            det_thresh: 0.5,
            track_thresh: 0.4,
            nms_dist: 0.3,
            min_hits: 2,
            match_dist: 2.0,
            weak_match_dist: 0.0,
            inactive_patience: 5,
            gate_chi2: 9.21,
            dt: 0.5,
            accel_std: 1.0,
            measure_std: 0.15,
            edge_margin: 0.0,
            report_coasting: 0,
            coast_support: 0.0,
            absent_view_thresh: 0.0,
        }
    }
}

impl SortConfig {
    /// How far from its prediction a track may take a weak detection, metres.
    /// The score above which a detection starts a track, `absent_view` where a camera the
    /// timestep lacks would see it.
    pub fn birth_thresh(&self, absent_view: bool) -> f64 {
        if absent_view && self.absent_view_thresh > 0.0 {
            self.absent_view_thresh.max(self.det_thresh)
        } else {
            self.det_thresh
        }
    }

    pub fn weak_reach(&self) -> f64 {
        if self.weak_match_dist > 0.0 {
            self.weak_match_dist.min(self.match_dist)
        } else {
            self.match_dist
        }
    }

    pub fn validate(&self) -> Result<()> {
        check_probability("det_thresh", self.det_thresh)?;
        check_probability("track_thresh", self.track_thresh)?;
        check_probability("coast_support", self.coast_support)?;
        check_probability("absent_view_thresh", self.absent_view_thresh)?;
        check_distance("nms_dist", self.nms_dist)?;
        if self.min_hits == 0 {
            bail!("tracker field `min_hits`: must be at least 1");
        }
        check_distance("edge_margin", self.edge_margin)?;
        check_distance("weak_match_dist", self.weak_match_dist)?;
        for (field, value) in [
            ("match_dist", self.match_dist),
            ("gate_chi2", self.gate_chi2),
            ("dt", self.dt),
            ("accel_std", self.accel_std),
            ("measure_std", self.measure_std),
        ] {
            if !(value.is_finite() && value > 0.0) {
                bail!("tracker field `{field}`: must be a positive number, got {value}");
            }
        }
        Ok(())
    }

    pub fn knobs_mut(&mut self) -> Vec<(&'static str, Knob<'_>)> {
        vec![
            ("det_thresh", Knob::Number(&mut self.det_thresh)),
            ("track_thresh", Knob::Number(&mut self.track_thresh)),
            ("nms_dist", Knob::Number(&mut self.nms_dist)),
            ("min_hits", Knob::Count(&mut self.min_hits)),
            ("match_dist", Knob::Number(&mut self.match_dist)),
            (
                "inactive_patience",
                Knob::Count(&mut self.inactive_patience),
            ),
            ("gate_chi2", Knob::Number(&mut self.gate_chi2)),
            ("dt", Knob::Number(&mut self.dt)),
            ("accel_std", Knob::Number(&mut self.accel_std)),
            ("measure_std", Knob::Number(&mut self.measure_std)),
            ("edge_margin", Knob::Number(&mut self.edge_margin)),
            ("report_coasting", Knob::Count(&mut self.report_coasting)),
            ("coast_support", Knob::Number(&mut self.coast_support)),
            ("weak_match_dist", Knob::Number(&mut self.weak_match_dist)),
            (
                "absent_view_thresh",
                Knob::Number(&mut self.absent_view_thresh),
            ),
        ]
    }
}
