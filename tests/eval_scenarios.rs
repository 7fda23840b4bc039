//! Property test against the reference tools: 214 generated scenarios (boxes and BEV points;
//! ids appearing, vanishing and swapping, empty frames and sequences, duplicate predictions
//! that tie, pairs exactly at the threshold) and groups of them combined, scored by
//! py-motmetrics and TrackEval in scripts/eval_fixtures.py. Both modes must agree on every
//! metric to 1e-6.
mod eval_common;

use eval_common::{load_json, mismatches};
use mcmot::eval::{
    evaluate, Detection, Euclidean, Frame, Iou, Mode, Point, Scores, Sequence, XywhBox,
};
use serde_json::Value;

fn detections<G>(rows: &Value, geometry: impl Fn(&[f64]) -> G) -> Vec<Detection<G>> {
    rows.as_array()
        .unwrap()
        .iter()
        .map(|row| {
            let v: Vec<f64> = row
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            Detection {
                id: v[0] as i64,
                geometry: geometry(&v[1..]),
            }
        })
        .collect()
}

fn sequence<G>(
    scenario: &Value,
    keep_empty: bool,
    geometry: impl Fn(&[f64]) -> G + Copy,
) -> Sequence<G> {
    let frames = scenario["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| Frame {
            number: f["frame"].as_i64().unwrap(),
            gt: detections(&f["gt"], geometry),
            pred: detections(&f["pred"], geometry),
        })
        .filter(|f| keep_empty || !f.gt.is_empty() || !f.pred.is_empty())
        .collect();
    Sequence { frames }
}

/// Box scenarios went through MOTChallenge files, which cannot hold an empty frame.
fn score(scenario: &Value, mode: Mode) -> Scores {
    let threshold = scenario["threshold"].as_f64().unwrap();
    match scenario["kind"].as_str().unwrap() {
        "boxes" => {
            let boxes = sequence(scenario, false, |v| XywhBox {
                x: v[0],
                y: v[1],
                w: v[2],
                h: v[3],
            });
            evaluate(&boxes, &Iou { min_iou: threshold }, mode).unwrap()
        }
        _ => {
            let points = sequence(scenario, true, |v| Point { x: v[0], y: v[1] });
            evaluate(&points, &Euclidean { threshold }, mode).unwrap()
        }
    }
}

#[test]
fn both_modes_agree_with_both_tools_on_generated_scenarios() {
    let fixture = load_json("random_scenarios.json");
    let scenarios = fixture["scenarios"].as_array().unwrap();
    assert!(scenarios.len() >= 200);
    let mut wrong = Vec::new();
    for (mode, key) in [
        (Mode::Motmetrics, "motmetrics"),
        (Mode::Trackeval, "trackeval"),
    ] {
        let scores: Vec<Scores> = scenarios.iter().map(|s| score(s, mode)).collect();
        for (k, (scenario, s)) in scenarios.iter().zip(&scores).enumerate() {
            let context = format!("{key} scenario {k}");
            wrong.extend(mismatches(
                &context,
                &scenario["expected"][key],
                &s.metrics(),
            ));
        }
        for (g, group) in fixture["groups"].as_array().unwrap().iter().enumerate() {
            let members: Vec<Scores> = group["members"]
                .as_array()
                .unwrap()
                .iter()
                .map(|m| scores[m.as_u64().unwrap() as usize].clone())
                .collect();
            let context = format!("{key} group {g}");
            let combined = Scores::combine(&members).metrics();
            wrong.extend(mismatches(&context, &group["expected"][key], &combined));
        }
    }
    assert!(
        wrong.is_empty(),
        "{} mismatches:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
}
