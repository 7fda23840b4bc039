//! MODA, MODP, precision and recall in BEV: MVDet's CLEAR MOD on generated scenes, against
//! the values of scripts/mod_fixtures.py (MVDet's steps in Python with SciPy), and `mcmot eval`
//! reporting them consistently with its own counts on a synthetic dataset.
use mcmot::dataset::Dataset;
use mcmot::eval::bev_tracks::BevTrackRow;
use mcmot::eval::clear_mod::mod_counts;
use mcmot::eval::dataset_eval::write_predictions;
use mcmot::eval::{Detection, Frame, Point, Sequence};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn points(value: &Value) -> Vec<Detection<Point>> {
    value
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .map(|(id, xy)| Detection {
            id: id as i64,
            geometry: Point {
                x: xy[0].as_f64().unwrap(),
                y: xy[1].as_f64().unwrap(),
            },
        })
        .collect()
}

/// A fixture ratio: a number, or "NaN" for 0/0.
fn same_ratio(actual: f64, expected: &Value) -> bool {
    match expected.as_f64() {
        Some(e) => (actual - e).abs() < 1e-12,
        None => expected == "NaN" && actual.is_nan(),
    }
}

#[test]
fn counts_and_ratios_match_mvdets_formula_on_generated_scenes() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/eval/mod_scenarios.json");
    let fixture: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let scenarios = fixture["scenarios"].as_array().unwrap();
    assert!(scenarios.len() >= 50);
    for (k, scenario) in scenarios.iter().enumerate() {
        let frames = scenario["frames"]
            .as_array()
            .unwrap()
            .iter()
            .enumerate()
            .map(|(number, frame)| Frame {
                number: number as i64,
                gt: points(&frame["gt"]),
                pred: points(&frame["pred"]),
            })
            .collect();
        let sequence = Sequence { frames };
        for (threshold, expected) in scenario["expected"].as_object().unwrap() {
            let counts = mod_counts(&sequence, threshold.parse().unwrap());
            let label = format!("scenario {k} at {threshold} m");
            let count = |name: &str| expected[name].as_u64().unwrap() as usize;
            assert_eq!(counts.num_objects, count("num_objects"), "{label}");
            assert_eq!(counts.true_positives, count("tp"), "{label}");
            assert_eq!(counts.false_positives, count("fp"), "{label}");
            assert_eq!(counts.misses, count("fn"), "{label}");
            for (name, actual) in [
                ("moda", counts.moda()),
                ("modp", counts.modp()),
                ("precision", counts.precision()),
                ("recall", counts.recall()),
            ] {
                assert!(
                    same_ratio(actual, &expected[name]),
                    "{label}: {name} {actual} vs {}",
                    expected[name]
                );
            }
        }
    }
}

fn mcmot(args: &[&str], dirs: &[&Path]) -> std::process::Output {
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(args)
        .args(dirs)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

#[test]
fn eval_reports_moda_and_modp_consistent_with_its_counts() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let synth = [
        "synth",
        "--frames",
        "12",
        "--people",
        "5",
        "--width",
        "160",
        "--height",
        "90",
        "--cameras",
        "C1,C5",
        "--seed",
        "4",
        "--out",
    ];
    mcmot(&synth, &[&data]);
    let dataset = Dataset::open(&data, None).unwrap();
    // The people's own positions, with every third one dropped (FN), every fifth moved 0.7 m
    // (a match at 1 m only) and one false alarm per frame far outside the area.
    let mut tracks = Vec::new();
    for frame in &dataset.frames {
        for (k, (id, mut cylinder)) in dataset.targets(frame).into_iter().enumerate() {
            if k % 3 == 2 {
                continue;
            }
            if k % 5 == 0 {
                cylinder.x += 0.7;
            }
            tracks.push(BevTrackRow {
                frame: i64::from(frame.frame),
                id,
                cylinder,
                score: 1.0,
            });
        }
        let mut alarm = tracks.last().unwrap().cylinder;
        alarm.x += 100.0;
        tracks.push(BevTrackRow {
            frame: i64::from(frame.frame),
            id: 1000,
            cylinder: alarm,
            score: 1.0,
        });
    }
    let pred = dir.path().join("pred");
    write_predictions(&pred, &dataset, &tracks).unwrap();

    let output = mcmot(
        &["eval", "--split", "all", "--json", "--data"],
        &[&data, Path::new("--pred"), &pred],
    );
    let report: Value = serde_json::from_slice(&output.stdout).unwrap();
    let detection = report["bev_detection"].as_object().unwrap();
    assert_eq!(detection.len(), 2);
    let mut true_positives = Vec::new();
    for (threshold, row) in detection {
        let count = |name: &str| row[name].as_u64().unwrap() as f64;
        let (gt, tp, fp, fn_) = (count("num_objects"), count("tp"), count("fp"), count("fn"));
        assert_eq!(
            gt,
            report["bev"][threshold]["num_objects"].as_f64().unwrap()
        );
        assert_eq!(tp + fn_, gt);
        assert_eq!(tp + fp, tracks.len() as f64);
        let ratio = |name: &str| row[name].as_f64().unwrap();
        assert!((ratio("moda") - (1.0 - (fp + fn_) / gt)).abs() < 1e-12);
        assert!((ratio("precision") - tp / (tp + fp)).abs() < 1e-12);
        assert!((ratio("recall") - tp / gt).abs() < 1e-12);
        assert!(ratio("modp") > 0.0 && ratio("modp") <= 1.0);
        assert!(ratio("moda") < 1.0 && fp >= dataset.frames.len() as f64);
        true_positives.push((threshold.clone(), tp));
    }
    // The moved positions match at 1 m and not at 0.5 m.
    true_positives.sort_by(|a, b| a.0.cmp(&b.0));
    assert!(
        true_positives[0].1 < true_positives[1].1,
        "{true_positives:?}"
    );

    let table = mcmot(
        &["eval", "--split", "all", "--data"],
        &[&data, Path::new("--pred"), &pred],
    );
    let text = String::from_utf8(table.stdout).unwrap();
    assert!(text.contains("MODA") && text.contains("MODP"), "{text}");
}
