//! TrackEval's `CLEAR.eval_sequence`: per frame, score = 1000·(pair continues the previous
//! frame's match) + similarity, zeroed below the threshold, then a max-sum assignment. A frame
//! without ground truth or without predictions leaves the previous matches in place, so they
//! still earn the bonus after it. MT needs a tracked ratio > 0.8; Frag = segments − 1.
use super::DenseIds;
use crate::eval::assignment::min_cost_assignment;
use crate::eval::matrix::Matrix;
use crate::eval::pairwise::PairwiseFrame;
use crate::eval::scores::ClearCounts;

pub fn clear_counts(frames: &[PairwiseFrame], threshold: f64) -> ClearCounts {
    let ids = DenseIds::new(frames);
    let mut counts = ClearCounts {
        num_frames: frames.len(),
        ..ClearCounts::default()
    };
    let n = ids.num_gt_ids;
    let mut gt_count = vec![0usize; n];
    let mut matched_count = vec![0usize; n];
    let mut segments = vec![0usize; n];
    // For IDSW: the tracker id last matched, ever. For the bonus: matched in the previous frame.
    let mut last_tracker: Vec<Option<usize>> = vec![None; n];
    let mut previous_tracker: Vec<Option<usize>> = vec![None; n];
    for (t, frame) in frames.iter().enumerate() {
        let (gt, pred) = (&ids.gt[t], &ids.pred[t]);
        counts.num_objects += gt.len();
        counts.num_predictions += pred.len();
        if gt.is_empty() {
            counts.false_positives += pred.len();
            continue;
        }
        if pred.is_empty() {
            counts.misses += gt.len();
            gt.iter().for_each(|&g| gt_count[g] += 1);
            continue;
        }
        let similarity = &frame.similarities;
        let score = Matrix::from_fn(gt.len(), pred.len(), |i, j| {
            let s = similarity.get(i, j);
            if s < threshold - f64::EPSILON {
                0.0
            } else {
                let continues = previous_tracker[gt[i]] == Some(pred[j]);
                1000.0 * f64::from(u8::from(continues)) + s
            }
        });
        let matches: Vec<(usize, usize)> = min_cost_assignment(&score.map(|v| -v))
            .into_iter()
            .filter(|&(i, j)| score.get(i, j) > f64::EPSILON)
            .collect();
        for &(i, j) in &matches {
            let (g, p) = (gt[i], pred[j]);
            if last_tracker[g].is_some_and(|last| last != p) {
                counts.switches += 1;
            }
        }
        gt.iter().for_each(|&g| gt_count[g] += 1);
        let was_tracked: Vec<bool> = previous_tracker.iter().map(Option::is_some).collect();
        previous_tracker.iter_mut().for_each(|p| *p = None);
        for &(i, j) in &matches {
            let (g, p) = (gt[i], pred[j]);
            matched_count[g] += 1;
            last_tracker[g] = Some(p);
            previous_tracker[g] = Some(p);
            if !was_tracked[g] {
                segments[g] += 1;
            }
            counts.match_term_sum += similarity.get(i, j);
        }
        counts.matches += matches.len();
        counts.misses += gt.len() - matches.len();
        counts.false_positives += pred.len() - matches.len();
    }
    for g in (0..n).filter(|&g| gt_count[g] > 0) {
        let ratio = matched_count[g] as f64 / gt_count[g] as f64;
        if ratio > 0.8 {
            counts.mostly_tracked += 1;
        } else if ratio >= 0.2 {
            counts.partially_tracked += 1;
        }
    }
    counts.mostly_lost = n - counts.mostly_tracked - counts.partially_tracked;
    counts.num_unique_objects = n;
    counts.fragmentations = segments.iter().filter(|&&s| s > 0).map(|s| s - 1).sum();
    counts
}
