//! Pluggable pair distances, each in the exact floating-point form of both reference tools,
//! so that pairs right at a threshold fall on the same side as in Python.

/// A ground-plane point in metres (BEV).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub x: f64,
    pub y: f64,
}

/// A box as MOTChallenge files give it: top-left corner, width and height, in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct XywhBox {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
}

/// How a ground-truth and a predicted geometry compare, in each tool's terms.
pub trait Distance {
    type Geometry;

    /// py-motmetrics: the distance of the pair, or `None` past the threshold ("do not pair").
    fn motmetrics_distance(&self, gt: &Self::Geometry, pred: &Self::Geometry) -> Option<f64>;

    /// TrackEval: a similarity in [0, 1] (IoU for boxes), used by its CLEAR, Identity and HOTA.
    fn trackeval_similarity(&self, gt: &Self::Geometry, pred: &Self::Geometry) -> f64;

    /// TrackEval: the similarity a CLEAR or Identity match needs.
    fn trackeval_threshold(&self) -> f64;
}

/// Euclidean distance on the ground plane with a match threshold in metres.
///
/// py-motmetrics: `compare_to_groundtruth(..., 'euc', distth=threshold)`, i.e. pairs with a
/// squared distance above `threshold²` are forbidden and matches cost the distance.
/// TrackEval (its MOT15-3D Euclidean similarity): `max(0, 1 − d / (2·threshold))` with a match
/// threshold of 0.5, so a match again means `d ≤ threshold`; HOTA's α = 0.5 is `d = threshold`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Euclidean {
    pub threshold: f64,
}

impl Distance for Euclidean {
    type Geometry = Point;

    fn motmetrics_distance(&self, gt: &Point, pred: &Point) -> Option<f64> {
        let squared = squared_distance(gt, pred);
        (squared <= self.threshold * self.threshold).then(|| squared.sqrt())
    }

    fn trackeval_similarity(&self, gt: &Point, pred: &Point) -> f64 {
        let zero_distance = 2.0 * self.threshold;
        (1.0 - squared_distance(gt, pred).sqrt() / zero_distance).max(0.0)
    }

    fn trackeval_threshold(&self) -> f64 {
        0.5
    }
}

fn squared_distance(a: &Point, b: &Point) -> f64 {
    let (dx, dy) = (a.x - b.x, a.y - b.y);
    dx * dx + dy * dy
}

/// Box overlap with a minimum IoU for a match.
///
/// py-motmetrics: `compare_to_groundtruth(..., 'iou', distth=1 − min_iou)` on boxes loaded with
/// `loadtxt`, which moves every box by (−1, −1) for its MATLAB convention; the distance is
/// `1 − IoU`, forbidden above `1 − min_iou`. TrackEval: IoU, a match needs `IoU ≥ min_iou`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iou {
    pub min_iou: f64,
}

impl Distance for Iou {
    type Geometry = XywhBox;

    fn motmetrics_distance(&self, gt: &XywhBox, pred: &XywhBox) -> Option<f64> {
        let distance = 1.0 - motmetrics_iou(gt, pred);
        (distance <= 1.0 - self.min_iou).then_some(distance)
    }

    fn trackeval_similarity(&self, gt: &XywhBox, pred: &XywhBox) -> f64 {
        trackeval_iou(gt, pred)
    }

    fn trackeval_threshold(&self) -> f64 {
        self.min_iou
    }
}

/// `motmetrics.distances.boxiou` on boxes shifted as `motmetrics.io.loadtxt` shifts them.
fn motmetrics_iou(a: &XywhBox, b: &XywhBox) -> f64 {
    let corners = |r: &XywhBox| {
        let (x, y) = (r.x - 1.0, r.y - 1.0);
        ([x, y], [x + r.w, y + r.h])
    };
    let ((a_min, a_max), (b_min, b_max)) = (corners(a), corners(b));
    let size = |lo: [f64; 2], hi: [f64; 2]| [(hi[0] - lo[0]).max(0.0), (hi[1] - lo[1]).max(0.0)];
    let i_lo = [a_min[0].max(b_min[0]), a_min[1].max(b_min[1])];
    let i_hi = [a_max[0].min(b_max[0]), a_max[1].min(b_max[1])];
    let i = size(i_lo, i_hi);
    let i_vol = i[0] * i[1];
    let (sa, sb) = (size(a_min, a_max), size(b_min, b_max));
    let union = sa[0] * sa[1] + sb[0] * sb[1] - i_vol;
    if i_vol == 0.0 {
        0.0
    } else {
        i_vol / union
    }
}

/// TrackEval's `_calculate_box_ious` (xywh) for one pair.
fn trackeval_iou(a: &XywhBox, b: &XywhBox) -> f64 {
    let corners = |r: &XywhBox| [r.x, r.y, r.x + r.w, r.y + r.h];
    let (a, b) = (corners(a), corners(b));
    let intersection =
        (a[2].min(b[2]) - a[0].max(b[0])).max(0.0) * (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let area_a = (a[2] - a[0]) * (a[3] - a[1]);
    let area_b = (b[2] - b[0]) * (b[3] - b[1]);
    let union = area_a + area_b - intersection;
    let eps = f64::EPSILON;
    if area_a <= eps || area_b <= eps || union <= eps {
        0.0
    } else {
        intersection / union
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euclidean_threshold_is_inclusive_in_both_tools() {
        let d = Euclidean { threshold: 1.0 };
        let (a, b) = (Point { x: 0.0, y: 0.0 }, Point { x: 1.0, y: 0.0 });
        assert_eq!(d.motmetrics_distance(&a, &b), Some(1.0));
        assert_eq!(d.trackeval_similarity(&a, &b), 0.5);
        let far = Point { x: 1.0, y: 0.01 };
        assert_eq!(d.motmetrics_distance(&a, &far), None);
        assert!(d.trackeval_similarity(&a, &far) < 0.5);
    }

    #[test]
    fn iou_of_half_overlapping_boxes() {
        let d = Iou { min_iou: 0.5 };
        let a = XywhBox {
            x: 0.0,
            y: 0.0,
            w: 2.0,
            h: 1.0,
        };
        let b = XywhBox {
            x: 1.0,
            y: 0.0,
            w: 2.0,
            h: 1.0,
        };
        assert!((d.trackeval_similarity(&a, &b) - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(d.motmetrics_distance(&a, &b), None);
        assert_eq!(d.motmetrics_distance(&a, &a), Some(0.0));
        let degenerate = XywhBox {
            x: 0.0,
            y: 0.0,
            w: 0.0,
            h: 1.0,
        };
        assert_eq!(d.trackeval_similarity(&degenerate, &degenerate), 0.0);
    }
}
