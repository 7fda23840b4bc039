//! TrackEval's `Identity.eval_sequence`: the same global id assignment as IDF1's definition,
//! with pairs counted where the similarity reaches the threshold (no epsilon) and forbidden
//! dummy pairs costed 1e10.
use super::DenseIds;
use crate::eval::assignment::min_cost_assignment;
use crate::eval::matrix::Matrix;
use crate::eval::pairwise::PairwiseFrame;
use crate::eval::scores::IdentityCounts;

pub fn identity_counts(frames: &[PairwiseFrame], threshold: f64) -> IdentityCounts {
    let ids = DenseIds::new(frames);
    let num_gt_dets: usize = ids.gt.iter().map(Vec::len).sum();
    let num_pred_dets: usize = ids.pred.iter().map(Vec::len).sum();
    if num_pred_dets == 0 || num_gt_dets == 0 {
        return IdentityCounts {
            idtp: 0,
            idfp: num_pred_dets,
            idfn: num_gt_dets,
        };
    }
    let (ng, np) = (ids.num_gt_ids, ids.num_pred_ids);
    let mut potential = Matrix::filled(ng, np, 0.0);
    let mut gt_count = vec![0.0; ng];
    let mut pred_count = vec![0.0; np];
    for (t, frame) in frames.iter().enumerate() {
        for (i, &g) in ids.gt[t].iter().enumerate() {
            for (j, &p) in ids.pred[t].iter().enumerate() {
                if frame.similarities.get(i, j) >= threshold {
                    potential.set(g, p, potential.get(g, p) + 1.0);
                }
            }
        }
        ids.gt[t].iter().for_each(|&g| gt_count[g] += 1.0);
        ids.pred[t].iter().for_each(|&p| pred_count[p] += 1.0);
    }
    let n = ng + np;
    let fp = Matrix::from_fn(n, n, |r, c| match (r < ng, c < np) {
        (true, true) => pred_count[c] - potential.get(r, c),
        (false, true) if r - ng == c => pred_count[c],
        (false, true) => 1e10,
        _ => 0.0,
    });
    let fn_ = Matrix::from_fn(n, n, |r, c| match (r < ng, c < np) {
        (true, true) => gt_count[r] - potential.get(r, c),
        (true, false) if c - np == r => gt_count[r],
        (true, false) => 1e10,
        _ => 0.0,
    });
    let costs = Matrix::from_fn(n, n, |r, c| fp.get(r, c) + fn_.get(r, c));
    let pairs = min_cost_assignment(&costs);
    let idfn: f64 = pairs.iter().map(|&(r, c)| fn_.get(r, c)).sum();
    let idfp: f64 = pairs.iter().map(|&(r, c)| fp.get(r, c)).sum();
    IdentityCounts {
        idtp: num_gt_dets - idfn as usize,
        idfp: idfp as usize,
        idfn: idfn as usize,
    }
}
