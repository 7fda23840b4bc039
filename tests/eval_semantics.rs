//! The places where py-motmetrics and TrackEval differ, each on a hand-made sequence, with a
//! 1-D test distance: distance |a − b| (forbidden beyond the threshold), similarity 1 − |a − b|.
use mcmot::eval::{evaluate, Detection, Distance, Frame, Metrics, Mode, Scores, Sequence};

struct Line {
    threshold: f64,
}

impl Distance for Line {
    type Geometry = f64;
    fn motmetrics_distance(&self, gt: &f64, pred: &f64) -> Option<f64> {
        let d = (gt - pred).abs();
        (d <= self.threshold).then_some(d)
    }
    fn trackeval_similarity(&self, gt: &f64, pred: &f64) -> f64 {
        (1.0 - (gt - pred).abs()).max(0.0)
    }
    fn trackeval_threshold(&self) -> f64 {
        1.0 - self.threshold
    }
}

type Dets = &'static [(i64, f64)];

fn sequence(frames: &[(Dets, Dets)]) -> Sequence<f64> {
    let dets = |d: Dets| {
        d.iter()
            .map(|&(id, geometry)| Detection { id, geometry })
            .collect()
    };
    Sequence {
        frames: frames
            .iter()
            .enumerate()
            .map(|(t, (gt, pred))| Frame {
                number: t as i64 + 1,
                gt: dets(gt),
                pred: dets(pred),
            })
            .collect(),
    }
}

fn both(frames: &[(Dets, Dets)], threshold: f64) -> (Metrics, Metrics) {
    let s = sequence(frames);
    let d = Line { threshold };
    (
        evaluate(&s, &d, Mode::Motmetrics).unwrap().metrics(),
        evaluate(&s, &d, Mode::Trackeval).unwrap().metrics(),
    )
}

#[test]
fn motmetrics_carries_the_last_ever_match_trackeval_only_the_previous_frames() {
    // Object 1 is matched to 1, then absent for a frame in which object 2 is matched, then
    // 1 (within the threshold) and 2 (closer) both lie near it.
    let (mm, te) = both(
        &[
            (&[(1, 0.0)], &[(1, 0.0)]),
            (&[(2, 5.0)], &[(3, 5.0)]),
            (&[(1, 0.0)], &[(1, 0.4), (2, 0.0)]),
        ],
        0.5,
    );
    assert_eq!((mm.idsw, mm.fp), (0, 1), "py-motmetrics keeps 1 ↔ 1");
    // TrackEval's bonus lasts one frame, which frame 2 used for other ids.
    assert_eq!((te.idsw, te.fp), (1, 1), "TrackEval takes the closer 2");
}

#[test]
fn a_frame_without_predictions_keeps_trackevals_previous_match() {
    let (_, te) = both(
        &[
            (&[(1, 0.0)], &[(1, 0.0)]),
            (&[(1, 0.0)], &[]),
            (&[(1, 0.0)], &[(1, 0.4), (2, 0.0)]),
        ],
        0.5,
    );
    assert_eq!(te.idsw, 0);
}

#[test]
fn a_tracked_ratio_of_exactly_0_8_is_mostly_tracked_only_in_motmetrics() {
    let mut frames: Vec<(Dets, Dets)> = vec![
        (&[(1, 0.0)], &[(1, 0.0)]),
        (&[(1, 0.0)], &[(1, 0.0)]),
        (&[(1, 0.0)], &[(9, 3.0)]),
        (&[(1, 0.0)], &[(1, 0.0)]),
        (&[(1, 0.0)], &[(1, 0.0)]),
    ];
    let (mm, te) = both(&frames, 0.5);
    assert_eq!((mm.mt, mm.pt), (1, 0));
    assert_eq!((te.mt, te.pt), (0, 1));
    assert_eq!((mm.frag, te.frag), (1, 1));
    // Without any prediction in the gap frame, TrackEval skips it and sees no fragment.
    frames[2] = (&[(1, 0.0)], &[]);
    let (mm, te) = both(&frames, 0.5);
    assert_eq!((mm.frag, te.frag), (1, 0));
}

#[test]
fn motmetrics_maximizes_the_number_of_matches_trackeval_the_similarity_sum() {
    // 1 ↔ 1 is perfect, but taking it leaves object 2 alone; the crossed pairs give two.
    let (mm, te) = both(&[(&[(1, 0.0), (2, -0.65)], &[(1, 0.0), (2, 0.65)])], 0.7);
    assert_eq!((mm.fp, mm.fn_), (0, 0));
    assert_eq!((te.fp, te.fn_), (1, 1));
}

#[test]
fn empty_frames_and_empty_sides_are_defined() {
    let (mm, te) = both(&[(&[], &[]), (&[(1, 0.0)], &[]), (&[], &[(7, 0.0)])], 0.5);
    assert_eq!((mm.num_frames, mm.fn_, mm.fp, mm.mota), (3, 1, 1, -1.0));
    assert!(mm.motp.is_nan() && mm.precision == 0.0);
    assert_eq!((te.fn_, te.fp, te.mota, te.motp), (1, 1, -1.0, 0.0));
    assert_eq!(te.hota, 0.0);
}

#[test]
fn combining_sums_counts_and_recomputes_ratios() {
    let a = sequence(&[(&[(1, 0.0)], &[(1, 0.0)])]);
    let b = sequence(&[(&[(1, 0.0), (2, 3.0)], &[(5, 0.1)])]);
    let d = Line { threshold: 0.5 };
    for mode in [Mode::Motmetrics, Mode::Trackeval] {
        let parts = [
            evaluate(&a, &d, mode).unwrap(),
            evaluate(&b, &d, mode).unwrap(),
        ];
        let combined = Scores::combine(&parts).metrics();
        assert_eq!(
            (combined.num_objects, combined.fn_, combined.num_frames),
            (3, 1, 2)
        );
        assert!((combined.recall - 2.0 / 3.0).abs() < 1e-12, "{mode:?}");
        assert!((combined.mota - 2.0 / 3.0).abs() < 1e-12, "{mode:?}");
    }
}
