//! A person's re-identification embedding from the model's head (`AssociationMaps`), and a
//! track's, which follows the embeddings of the detections it takes.
use serde::{Deserialize, Serialize};

/// A track's embedding follows its detections' with this weight on the past (an
/// exponential mean, as FairMOT's).
const MOMENTUM: f32 = 0.8;

/// A unit-length vector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Embedding(pub Vec<f32>);

impl Embedding {
    /// Cosine distance: 0 for the same direction, at most 2.
    pub fn distance(&self, other: &Embedding) -> f64 {
        let dot: f64 = self
            .0
            .iter()
            .zip(&other.0)
            .map(|(a, b)| f64::from(*a) * f64::from(*b))
            .sum();
        1.0 - dot
    }

    /// This embedding moved towards `seen`, then scaled back to unit length.
    pub fn follow(&mut self, seen: &Embedding) {
        for (mine, new) in self.0.iter_mut().zip(&seen.0) {
            *mine = MOMENTUM * *mine + (1.0 - MOMENTUM) * new;
        }
        let norm = self.0.iter().map(|v| v * v).sum::<f32>().sqrt().max(1e-6);
        for v in &mut self.0 {
            *v /= norm;
        }
    }
}
