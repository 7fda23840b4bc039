//! py-motmetrics' identity measures (`id_global_assignment`): one global assignment of object
//! ids to hypothesis ids (plus a dummy per id) minimizing IDFP + IDFN, where a pair's true
//! positives are the frames in which its distance is within the threshold.
use crate::eval::assignment::motmetrics_assignment;
use crate::eval::frame_data::TrackId;
use crate::eval::matrix::Matrix;
use crate::eval::pairwise::PairwiseFrame;
use crate::eval::scores::IdentityCounts;
use std::collections::{BTreeMap, HashMap};

pub fn identity_counts(frames: &[PairwiseFrame]) -> IdentityCounts {
    let mut object_frames: BTreeMap<TrackId, usize> = BTreeMap::new();
    let mut hypothesis_frames: BTreeMap<TrackId, usize> = BTreeMap::new();
    let mut overlaps: HashMap<(TrackId, TrackId), usize> = HashMap::new();
    for frame in frames {
        for &o in &frame.gt_ids {
            *object_frames.entry(o).or_default() += 1;
        }
        for &h in &frame.pred_ids {
            *hypothesis_frames.entry(h).or_default() += 1;
        }
        for (i, &o) in frame.gt_ids.iter().enumerate() {
            for (j, &h) in frame.pred_ids.iter().enumerate() {
                if frame.distances.get(i, j).is_finite() {
                    *overlaps.entry((o, h)).or_default() += 1;
                }
            }
        }
    }
    let (no, nh) = (object_frames.len(), hypothesis_frames.len());
    let object_index: HashMap<TrackId, usize> = object_frames
        .keys()
        .enumerate()
        .map(|(r, &o)| (o, r))
        .collect();
    let hypothesis_index: HashMap<TrackId, usize> = hypothesis_frames
        .keys()
        .enumerate()
        .map(|(c, &h)| (h, c))
        .collect();

    // Rows: objects then one dummy per hypothesis; columns: hypotheses then one dummy per object.
    let n = no + nh;
    let mut fp = Matrix::filled(n, n, 0.0);
    let mut fn_ = Matrix::filled(n, n, 0.0);
    for r in 0..n {
        for c in 0..n {
            if r >= no && c < nh {
                fp.set(r, c, f64::NAN);
            }
            if r < no && c >= nh {
                fn_.set(r, c, f64::NAN);
            }
        }
    }
    for (r, &count) in object_frames.values().enumerate() {
        for c in 0..nh {
            fn_.set(r, c, count as f64);
        }
        fn_.set(r, nh + r, count as f64);
    }
    for (c, &count) in hypothesis_frames.values().enumerate() {
        for r in 0..no {
            fp.set(r, c, count as f64);
        }
        fp.set(c + no, c, count as f64);
    }
    for (&(o, h), &count) in &overlaps {
        let (r, c) = (object_index[&o], hypothesis_index[&h]);
        fp.set(r, c, fp.get(r, c) - count as f64);
        fn_.set(r, c, fn_.get(r, c) - count as f64);
    }
    let costs = Matrix::from_fn(n, n, |r, c| fp.get(r, c) + fn_.get(r, c));
    let pairs = motmetrics_assignment(&costs);
    let idfp: f64 = pairs.iter().map(|&(r, c)| fp.get(r, c)).sum();
    let idfn: f64 = pairs.iter().map(|&(r, c)| fn_.get(r, c)).sum();
    let num_objects: usize = object_frames.values().sum();
    IdentityCounts {
        idtp: num_objects - idfn as usize,
        idfp: idfp as usize,
        idfn: idfn as usize,
    }
}
