//! How SORT on the heatmap uses the model's association heads (`sort-heatmap`): the motion
//! head's predicted previous position (TrackTacular) and the re-identification embedding
//! (EarlyBird, DeepSORT), in the association cost, as a gate, and to re-identify lost tracks.
use super::config::Knob;
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearnedConfig {
    /// How much a track seen the step before is matched by where the motion head says each
    /// detection was then, against the Kalman prediction: the ground distance is
    /// (1 − w) × |prediction − detection| + w × |last position − detection's previous one|
    /// (0: the Kalman filter alone).
    pub motion_weight: f64,
    /// Metres of cost per unit of cosine distance between a track's embedding and a
    /// detection's (0: position alone decides).
    pub embedding_weight: f64,
    /// Largest cosine distance that may be associated (distances never exceed 2).
    pub embedding_gate: f64,
    /// Steps after its last detection during which an unseen track may be re-identified by
    /// its embedding (0: never).
    pub embedding_reid_patience: u32,
    /// Largest cosine distance at which a track is re-identified.
    pub embedding_reid_gate: f64,
    /// The fastest a person is taken to walk, m/s: how far from where a track was last seen
    /// it may be re-identified.
    pub embedding_reid_speed: f64,
}

impl Default for LearnedConfig {
    fn default() -> Self {
        Self {
            motion_weight: 0.0,
            embedding_weight: 0.0,
            embedding_gate: 2.0,
            embedding_reid_patience: 0,
            embedding_reid_gate: 0.3,
            embedding_reid_speed: 2.0,
        }
    }
}

impl LearnedConfig {
    /// Whether any knob reads the heads' outputs.
    pub fn is_active(&self) -> bool {
        self.reads_motion() || self.reads_embeddings()
    }

    /// Whether a knob reads the motion head's predicted previous positions.
    pub fn reads_motion(&self) -> bool {
        self.motion_weight > 0.0
    }

    /// Whether a knob reads the detections' embeddings.
    pub fn reads_embeddings(&self) -> bool {
        self.embedding_weight > 0.0 || self.embedding_reid_patience > 0
    }

    pub fn validate(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.motion_weight) {
            bail!(
                "tracker field `motion_weight`: must be in [0, 1], got {}",
                self.motion_weight
            );
        }
        if !(self.embedding_weight.is_finite() && self.embedding_weight >= 0.0) {
            bail!("tracker field `embedding_weight`: must be a non-negative cost in metres");
        }
        for (field, value) in [
            ("embedding_gate", self.embedding_gate),
            ("embedding_reid_gate", self.embedding_reid_gate),
        ] {
            if !(value.is_finite() && value > 0.0) {
                bail!("tracker field `{field}`: must be a positive cosine distance, got {value}");
            }
        }
        if !(self.embedding_reid_speed.is_finite() && self.embedding_reid_speed > 0.0) {
            bail!("tracker field `embedding_reid_speed`: must be a positive speed in m/s");
        }
        Ok(())
    }

    pub fn knobs_mut(&mut self) -> Vec<(&'static str, Knob<'_>)> {
        vec![
            ("motion_weight", Knob::Number(&mut self.motion_weight)),
            ("embedding_weight", Knob::Number(&mut self.embedding_weight)),
            ("embedding_gate", Knob::Number(&mut self.embedding_gate)),
            (
                "embedding_reid_patience",
                Knob::Count(&mut self.embedding_reid_patience),
            ),
            (
                "embedding_reid_gate",
                Knob::Number(&mut self.embedding_reid_gate),
            ),
            (
                "embedding_reid_speed",
                Knob::Number(&mut self.embedding_reid_speed),
            ),
        ]
    }
}
