//! TrackEval semantics: its CLEAR, Identity and HOTA metric classes, fed the per-frame ids and
//! similarities directly (its dataset classes only add file parsing and class filtering).
pub mod clear;
pub mod hota;
pub mod identity;

use super::pairwise::PairwiseFrame;
use std::collections::BTreeSet;

/// TrackEval relabels ids on each side to 0..n in sorted order before scoring.
pub(crate) struct DenseIds {
    pub gt: Vec<Vec<usize>>,
    pub pred: Vec<Vec<usize>>,
    pub num_gt_ids: usize,
    pub num_pred_ids: usize,
}

impl DenseIds {
    pub fn new(frames: &[PairwiseFrame]) -> DenseIds {
        let relabel = |side: &dyn Fn(&PairwiseFrame) -> &Vec<i64>| {
            let sorted: Vec<i64> = frames
                .iter()
                .flat_map(|f| side(f).iter().copied())
                .collect::<BTreeSet<_>>()
                .into_iter()
                .collect();
            let dense = frames
                .iter()
                .map(|f| {
                    side(f)
                        .iter()
                        .map(|id| sorted.binary_search(id).expect("id is in its own set"))
                        .collect()
                })
                .collect();
            (dense, sorted.len())
        };
        let (gt, num_gt_ids) = relabel(&|f| &f.gt_ids);
        let (pred, num_pred_ids) = relabel(&|f| &f.pred_ids);
        DenseIds {
            gt,
            pred,
            num_gt_ids,
            num_pred_ids,
        }
    }
}

/// numpy's pairwise summation of a contiguous run, as `ndarray.sum(axis=-1)` performs it:
/// the rounding decides near-ties in HOTA's alignment scores, so it is reproduced exactly.
pub(crate) fn numpy_sum(values: &[f64]) -> f64 {
    const BLOCK: usize = 128;
    let n = values.len();
    if n < 8 {
        values.iter().fold(0.0, |acc, v| acc + v)
    } else if n <= BLOCK {
        let mut r = [0.0; 8];
        r.copy_from_slice(&values[..8]);
        let full = n - n % 8;
        for chunk in values[8..full].chunks_exact(8) {
            for k in 0..8 {
                r[k] += chunk[k];
            }
        }
        let mut sum = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for v in &values[full..] {
            sum += v;
        }
        sum
    } else {
        let half = (n / 2) - (n / 2) % 8;
        numpy_sum(&values[..half]) + numpy_sum(&values[half..])
    }
}
