//! The per-frame pair tables both tools start from: ids on each side, py-motmetrics distances
//! (NaN where pairing is forbidden) and TrackEval similarities.
use super::distance::Distance;
use super::frame_data::{Sequence, TrackId};
use super::matrix::Matrix;

pub struct PairwiseFrame {
    pub gt_ids: Vec<TrackId>,
    pub pred_ids: Vec<TrackId>,
    /// `gt × pred`, py-motmetrics' distance or NaN.
    pub distances: Matrix,
    /// `gt × pred`, TrackEval's similarity.
    pub similarities: Matrix,
}

pub fn pairwise_frames<D: Distance>(
    sequence: &Sequence<D::Geometry>,
    distance: &D,
) -> Vec<PairwiseFrame> {
    sequence
        .frames
        .iter()
        .map(|frame| {
            let (gt, pred) = (&frame.gt, &frame.pred);
            PairwiseFrame {
                gt_ids: gt.iter().map(|d| d.id).collect(),
                pred_ids: pred.iter().map(|d| d.id).collect(),
                distances: Matrix::from_fn(gt.len(), pred.len(), |i, j| {
                    distance
                        .motmetrics_distance(&gt[i].geometry, &pred[j].geometry)
                        .unwrap_or(f64::NAN)
                }),
                similarities: Matrix::from_fn(gt.len(), pred.len(), |i, j| {
                    distance.trackeval_similarity(&gt[i].geometry, &pred[j].geometry)
                }),
            }
        })
        .collect()
}
