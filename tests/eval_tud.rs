//! py-motmetrics' own TUD sequences: every value its test suite asserts (and every other
//! metric) per sequence and combined, in both tools' semantics, against values the tools
//! computed (scripts/eval_fixtures.py).
mod eval_common;

use eval_common::{fixture, load_json, mismatches};
use mcmot::eval::motchallenge::{box_sequence, read_motchallenge};
use mcmot::eval::{evaluate, Iou, Mode, Scores};

const SEQUENCES: [&str; 2] = ["TUD-Campus", "TUD-Stadtmitte"];

fn scores(mode: Mode) -> Vec<Scores> {
    SEQUENCES
        .iter()
        .map(|name| {
            let gt = read_motchallenge(&fixture(&format!("{name}/gt.txt"))).unwrap();
            let pred = read_motchallenge(&fixture(&format!("{name}/test.txt"))).unwrap();
            evaluate(&box_sequence(&gt, &pred), &Iou { min_iou: 0.5 }, mode).unwrap()
        })
        .collect()
}

fn check(mode: Mode, key: &str) {
    let expected = &load_json("tud_expected.json")[key];
    let per_sequence = scores(mode);
    let mut wrong = Vec::new();
    for (name, s) in SEQUENCES.iter().zip(&per_sequence) {
        wrong.extend(mismatches(name, &expected[name], &s.metrics()));
    }
    let overall = Scores::combine(&per_sequence).metrics();
    wrong.extend(mismatches("OVERALL", &expected["OVERALL"], &overall));
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn motmetrics_mode_reproduces_py_motmetrics_on_tud() {
    check(Mode::Motmetrics, "motmetrics");
}

#[test]
fn trackeval_mode_reproduces_trackeval_on_tud() {
    check(Mode::Trackeval, "trackeval");
}

#[test]
fn tud_campus_matches_the_values_py_motmetrics_asserts() {
    let campus = &scores(Mode::Motmetrics)[0].metrics();
    assert_eq!(
        (campus.fp, campus.fn_, campus.idsw, campus.frag),
        (13, 150, 7, 7)
    );
    assert_eq!((campus.mt, campus.pt, campus.ml), (1, 6, 1));
    assert!((campus.mota - 0.526462).abs() < 1e-6);
    assert!((campus.idf1 - 0.557659).abs() < 1e-6);
    assert!((campus.motp - 0.277201).abs() < 1e-6);
}
