//! CLEAR MOD on the ground plane, as MVDet, MVDeTr and EarlyBird report it on WILDTRACK
//! (MVDet's `CLEAR_MOD_HUN`): each frame on its own, ground truth and detections are paired by
//! the Hungarian algorithm on their distance, and a pair closer than the threshold is a true
//! positive. Identities play no part.
//!
//! MODA = 1 − (FP + FN) / GT, MODP = Σ_TP (1 − d / threshold) / TP, precision = TP / (TP + FP),
//! recall = TP / GT. MVDet prints them in percent and clips each at 0 (so an undefined value
//! reads 0); here they are fractions, undefined ones (no ground truth, no match) are NaN, and
//! MODA keeps its sign so that it always equals the formula on the reported counts.
use super::assignment::min_cost_assignment;
use super::frame_data::Sequence;
use super::matrix::Matrix;
use super::Point;

/// MVDet's cost for a pair beyond the threshold: large enough that the assignment first pairs
/// as many close detections as it can, and only then minimizes their distances.
const FAR_PAIR_COST: f64 = 1e6;

/// The counts behind MODA and MODP over a sequence.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ModCounts {
    /// Ground-truth points over all frames.
    pub num_objects: usize,
    pub true_positives: usize,
    pub false_positives: usize,
    pub misses: usize,
    /// Σ over true positives of `1 − d / threshold`.
    pub overlap_sum: f64,
}

impl ModCounts {
    /// Undefined (NaN) without ground truth, false alarms or not.
    pub fn moda(&self) -> f64 {
        if self.num_objects == 0 {
            return f64::NAN;
        }
        1.0 - (self.false_positives + self.misses) as f64 / self.num_objects as f64
    }

    pub fn modp(&self) -> f64 {
        self.overlap_sum / self.true_positives as f64
    }

    pub fn precision(&self) -> f64 {
        self.true_positives as f64 / (self.true_positives + self.false_positives) as f64
    }

    pub fn recall(&self) -> f64 {
        self.true_positives as f64 / self.num_objects as f64
    }
}

/// CLEAR MOD of `sequence` with a match at a distance strictly below `threshold` (metres).
pub fn mod_counts(sequence: &Sequence<Point>, threshold: f64) -> ModCounts {
    let mut counts = ModCounts::default();
    for frame in &sequence.frames {
        let distances = Matrix::from_fn(frame.gt.len(), frame.pred.len(), |i, j| {
            let (a, b) = (&frame.gt[i].geometry, &frame.pred[j].geometry);
            // MVDet's `sqrt(dx² + dy²)`, not `hypot`: a pair at the threshold then falls on
            // the same side.
            let (dx, dy) = (a.x - b.x, a.y - b.y);
            (dx * dx + dy * dy).sqrt()
        });
        let costs = distances.map(|d| if d > threshold { FAR_PAIR_COST } else { d });
        let matched: Vec<f64> = min_cost_assignment(&costs)
            .into_iter()
            .map(|(i, j)| costs.get(i, j))
            .filter(|&d| d < threshold)
            .collect();
        counts.num_objects += frame.gt.len();
        counts.true_positives += matched.len();
        counts.false_positives += frame.pred.len() - matched.len();
        counts.misses += frame.gt.len() - matched.len();
        counts.overlap_sum += matched.iter().map(|d| 1.0 - d / threshold).sum::<f64>();
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::{Detection, Frame};

    fn points(xs: &[(i64, f64, f64)]) -> Vec<Detection<Point>> {
        xs.iter()
            .map(|&(id, x, y)| Detection {
                id,
                geometry: Point { x, y },
            })
            .collect()
    }

    #[test]
    fn counts_follow_the_formulas_by_hand() {
        // Frame 1: two people found 0.1 m and 0.3 m off, and a detection far from anyone (FP).
        // Frame 2: one person, nothing found (FN). Frame 3: no one, one detection (FP).
        let sequence = Sequence {
            frames: vec![
                Frame {
                    number: 1,
                    gt: points(&[(1, 0.0, 0.0), (2, 5.0, 0.0)]),
                    pred: points(&[(7, 0.1, 0.0), (8, 5.0, 0.3), (9, 9.0, 9.0)]),
                },
                Frame {
                    number: 2,
                    gt: points(&[(1, 0.0, 0.0)]),
                    pred: Vec::new(),
                },
                Frame {
                    number: 3,
                    gt: Vec::new(),
                    pred: points(&[(7, 1.0, 1.0)]),
                },
            ],
        };
        let counts = mod_counts(&sequence, 0.5);
        assert_eq!(
            (
                counts.num_objects,
                counts.true_positives,
                counts.false_positives,
                counts.misses
            ),
            (3, 2, 2, 1)
        );
        assert!((counts.moda() - (1.0 - 3.0 / 3.0)).abs() < 1e-12);
        let modp = ((1.0 - 0.1 / 0.5) + (1.0 - 0.3 / 0.5)) / 2.0;
        assert!((counts.modp() - modp).abs() < 1e-12);
        assert!((counts.precision() - 0.5).abs() < 1e-12);
        assert!((counts.recall() - 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn a_pair_at_the_threshold_does_not_match_and_more_pairs_beat_closer_ones() {
        let at_threshold = Sequence {
            frames: vec![Frame {
                number: 1,
                gt: points(&[(1, 0.0, 0.0)]),
                pred: points(&[(1, 0.5, 0.0)]),
            }],
        };
        assert_eq!(mod_counts(&at_threshold, 0.5).true_positives, 0);
        // Greedy would pair gt 1 with the detection at 0.1 m and leave gt 2 alone; the
        // Hungarian pairing keeps both, each at 0.4 m.
        let crossing = Sequence {
            frames: vec![Frame {
                number: 1,
                gt: points(&[(1, 0.0, 0.0), (2, 0.5, 0.0)]),
                pred: points(&[(1, 0.1, 0.0), (2, -0.4, 0.0)]),
            }],
        };
        let counts = mod_counts(&crossing, 0.45);
        assert_eq!(counts.true_positives, 2);
        assert!((counts.modp() - (1.0 - 0.4 / 0.45)).abs() < 1e-9);
    }

    #[test]
    fn ratios_without_anything_to_count_are_undefined() {
        let empty = Sequence::<Point> { frames: Vec::new() };
        let counts = mod_counts(&empty, 0.5);
        assert!(counts.moda().is_nan() && counts.modp().is_nan());
        assert!(counts.precision().is_nan() && counts.recall().is_nan());
    }
}
