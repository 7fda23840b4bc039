//! TrackEval's `HOTA.eval_sequence`: a global alignment score per id pair from soft
//! (similarity-weighted) co-occurrence, one assignment per frame maximizing alignment ×
//! similarity, then detection, association and localization accuracy at each α.
use super::{numpy_sum, DenseIds};
use crate::eval::assignment::min_cost_assignment;
use crate::eval::matrix::Matrix;
use crate::eval::pairwise::PairwiseFrame;
use crate::eval::scores::{hota_alpha, HotaCounts, HOTA_ALPHAS};

pub fn hota_counts(frames: &[PairwiseFrame]) -> HotaCounts {
    let ids = DenseIds::new(frames);
    let num_gt_dets: usize = ids.gt.iter().map(Vec::len).sum();
    let num_pred_dets: usize = ids.pred.iter().map(Vec::len).sum();
    let mut res = HotaCounts::default();
    if num_pred_dets == 0 || num_gt_dets == 0 {
        res.fn_ = [num_gt_dets as f64; HOTA_ALPHAS];
        res.fp = [num_pred_dets as f64; HOTA_ALPHAS];
        return res;
    }
    res.loc_a = [0.0; HOTA_ALPHAS];
    let alignment = GlobalAlignment::new(frames, &ids);
    let matches_counts = match_detections(frames, &ids, &alignment.score, &mut res);
    score_associations(&mut res, &matches_counts, &alignment);
    res
}

/// How well each (gt id, pred id) pair aligns over the whole sequence, from every frame's
/// similarities, and how many detections each id has.
struct GlobalAlignment {
    score: Matrix,
    gt_count: Vec<f64>,
    pred_count: Vec<f64>,
}

impl GlobalAlignment {
    fn new(frames: &[PairwiseFrame], ids: &DenseIds) -> Self {
        let (ng, np) = (ids.num_gt_ids, ids.num_pred_ids);
        let mut potential = Matrix::filled(ng, np, 0.0);
        let mut gt_count = vec![0.0; ng];
        let mut pred_count = vec![0.0; np];
        for (t, frame) in frames.iter().enumerate() {
            let s = &frame.similarities;
            let (gt, pred) = (&ids.gt[t], &ids.pred[t]);
            // numpy sums along a row pairwise, down a column one row after another.
            let row_sums: Vec<f64> = s
                .values()
                .chunks(pred.len().max(1))
                .map(numpy_sum)
                .collect();
            let col_sums: Vec<f64> = (0..pred.len())
                .map(|j| (0..gt.len()).fold(0.0, |acc, i| acc + s.get(i, j)))
                .collect();
            for (i, &g) in gt.iter().enumerate() {
                for (j, &p) in pred.iter().enumerate() {
                    let denominator = col_sums[j] + row_sums[i] - s.get(i, j);
                    if denominator > f64::EPSILON {
                        potential.set(g, p, potential.get(g, p) + s.get(i, j) / denominator);
                    }
                }
            }
            gt.iter().for_each(|&g| gt_count[g] += 1.0);
            pred.iter().for_each(|&p| pred_count[p] += 1.0);
        }
        let score = Matrix::from_fn(ng, np, |g, p| {
            potential.get(g, p) / (gt_count[g] + pred_count[p] - potential.get(g, p))
        });
        Self {
            score,
            gt_count,
            pred_count,
        }
    }
}

/// Matches each frame's detections (weighing similarity by `alignment`) at every alpha,
/// counting TP, FN, FP and localization into `res`; the matches of each (gt id, pred id)
/// pair per alpha.
fn match_detections(
    frames: &[PairwiseFrame],
    ids: &DenseIds,
    alignment: &Matrix,
    res: &mut HotaCounts,
) -> Vec<Matrix> {
    let (ng, np) = (ids.num_gt_ids, ids.num_pred_ids);
    let mut matches_counts = vec![Matrix::filled(ng, np, 0.0); HOTA_ALPHAS];
    for (t, frame) in frames.iter().enumerate() {
        let (gt, pred) = (&ids.gt[t], &ids.pred[t]);
        if gt.is_empty() || pred.is_empty() {
            for a in 0..HOTA_ALPHAS {
                res.fp[a] += pred.len() as f64;
                res.fn_[a] += gt.len() as f64;
            }
            continue;
        }
        let s = &frame.similarities;
        let negated_score = Matrix::from_fn(gt.len(), pred.len(), |i, j| {
            -(alignment.get(gt[i], pred[j]) * s.get(i, j))
        });
        let pairs = min_cost_assignment(&negated_score);
        for (a, matches_count) in matches_counts.iter_mut().enumerate() {
            let alpha = hota_alpha(a);
            let matched: Vec<&(usize, usize)> = pairs
                .iter()
                .filter(|&&(i, j)| s.get(i, j) >= alpha - f64::EPSILON)
                .collect();
            let n = matched.len() as f64;
            res.tp[a] += n;
            res.fn_[a] += gt.len() as f64 - n;
            res.fp[a] += pred.len() as f64 - n;
            if !matched.is_empty() {
                res.loc_a[a] += matched.iter().map(|&&(i, j)| s.get(i, j)).sum::<f64>();
                for &&(i, j) in &matched {
                    let (g, p) = (gt[i], pred[j]);
                    matches_count.set(g, p, matches_count.get(g, p) + 1.0);
                }
            }
        }
    }
    matches_counts
}

/// The association scores (AssA, AssRe, AssPr) per alpha from each id pair's matches, and
/// the localization sums as means.
fn score_associations(
    res: &mut HotaCounts,
    matches_counts: &[Matrix],
    alignment: &GlobalAlignment,
) {
    for (a, m) in matches_counts.iter().enumerate() {
        let (mut ass_a, mut ass_re, mut ass_pr) = (0.0, 0.0, 0.0);
        for (g, &gt_dets) in alignment.gt_count.iter().enumerate() {
            for (p, &pred_dets) in alignment.pred_count.iter().enumerate() {
                let c = m.get(g, p);
                ass_a += c * (c / (gt_dets + pred_dets - c).max(1.0));
                ass_re += c * (c / gt_dets.max(1.0));
                ass_pr += c * (c / pred_dets.max(1.0));
            }
        }
        let tp = res.tp[a].max(1.0);
        res.ass_a[a] = ass_a / tp;
        res.ass_re[a] = ass_re / tp;
        res.ass_pr[a] = ass_pr / tp;
        res.loc_a[a] = res.loc_a[a].max(1e-10) / res.tp[a].max(1e-10);
    }
}
