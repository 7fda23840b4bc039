//! Generic per-frame ground truth and predictions: ids plus a geometry (a point, a box).
use super::EvalError;
use std::collections::HashSet;

/// Track and object ids as the files give them (MOTChallenge ids are integers).
pub type TrackId = i64;

#[derive(Debug, Clone, PartialEq)]
pub struct Detection<G> {
    pub id: TrackId,
    pub geometry: G,
}

/// One timestep. Detections keep their input order: both tools break assignment ties by it.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame<G> {
    /// The frame number, used to name the frame in errors and to order frames.
    pub number: i64,
    pub gt: Vec<Detection<G>>,
    pub pred: Vec<Detection<G>>,
}

/// The frames of one sequence (or one camera), in time order, empty frames included.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence<G> {
    pub frames: Vec<Frame<G>>,
}

impl<G> Frame<G> {
    pub fn empty(number: i64) -> Frame<G> {
        Frame {
            number,
            gt: Vec::new(),
            pred: Vec::new(),
        }
    }
}

impl<G> Sequence<G> {
    /// Rejects an id that occurs twice in one frame on the same side: neither tool defines
    /// what that means (py-motmetrics silently pairs one of them, TrackEval raises).
    pub fn check_unique_ids(&self) -> Result<(), EvalError> {
        for frame in &self.frames {
            for (side, detections) in [("ground truth", &frame.gt), ("prediction", &frame.pred)] {
                let mut seen = HashSet::new();
                for detection in detections {
                    if !seen.insert(detection.id) {
                        return Err(EvalError::DuplicateId {
                            side,
                            frame: frame.number,
                            id: detection.id,
                        });
                    }
                }
            }
        }
        Ok(())
    }

    pub fn num_gt(&self) -> usize {
        self.frames.iter().map(|f| f.gt.len()).sum()
    }

    pub fn num_pred(&self) -> usize {
        self.frames.iter().map(|f| f.pred.len()).sum()
    }
}
