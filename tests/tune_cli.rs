//! `mcmot tune`: tries each (detection threshold, track threshold, min_hits, patience, match
//! distance, Mahalanobis gate, Kalman noises, edge margin, look weight, look gate, re-identification
//! patience and gate) candidate on
//! validation frames, stores the best in the checkpoint (tensors and model config untouched),
//! scores what `mcmot track` then does, averages over extra sequences, and rejects bad input.
mod common;

use mcmot::model::checkpoint::read_tensors;
use mcmot::track::stored_config::read_tracker_config;
use mcmot::track::TrackerKind;
use std::path::Path;
use std::process::Command;

fn mcmot(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(args)
        .env("MCMOT_THREADS", "1")
        .current_dir(common::repo())
        .output()
        .unwrap()
}

fn ok(output: std::process::Output) -> String {
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// A row of the candidate table: the config's fifteen values, then IDF1 % and MOTA %.
struct Row {
    config: [f64; 15],
    idf1: f64,
    mota: f64,
}

fn table_rows(stdout: &str) -> Vec<Row> {
    stdout
        .lines()
        .filter_map(|line| {
            let v: Vec<f64> = line
                .split_whitespace()
                .map(|f| f.trim_end_matches('%').parse().ok())
                .collect::<Option<_>>()?;
            // 23 knobs (the first 15 are those these tests vary), IDF1 and MOTA.
            (v.len() == 25).then(|| Row {
                config: v[..15].try_into().unwrap(),
                idf1: v[23],
                mota: v[24],
            })
        })
        .collect()
}

#[test]
fn stores_the_best_candidate_and_keeps_the_weights() {
    let dir = tempfile::tempdir().unwrap();
    // The bundled model on a short sequence of its scene: real detections, weak and strong.
    let model = common::repo().join("models/default.safetensors");
    let (data, tuned) = (
        dir.path().join("data"),
        dir.path().join("tuned.safetensors"),
    );
    let s = |p: &Path| p.to_str().unwrap().to_owned();
    ok(mcmot(&[
        "synth",
        "--scene",
        "configs/scenes/wildtrack.toml",
        "--out",
        &s(&data),
        "--frames",
        "6",
        "--people",
        "8",
        "--seed",
        "5",
    ]));
    let (model_path, data_path, tuned_path) = (s(&model), s(&data), s(&tuned));
    let sequence = [
        "--data",
        &data_path,
        "--split",
        "all",
        "--tracker",
        "sort-heatmap",
    ];
    let stdout = ok(mcmot(
        &[
            &["tune", "--model", &model_path][..],
            &sequence,
            &[
                "--candidates",
                "0.5,0.6,0.7",
                "--track-candidates",
                "0.1,0.3",
                "--min-hits-candidates",
                "1,2",
                "--patience-candidates",
                "1,3",
                "--match-dist-candidates",
                "1,1.5",
                "--gate-chi2-candidates",
                "9.21",
                "--measure-std-candidates",
                "0.15,0.5",
                "--accel-std-candidates",
                "1",
                "--edge-margin-candidates",
                "0.5",
                "--report-coasting-candidates",
                "1",
                "--look-weight-candidates",
                "0,8",
                "--look-gate-candidates",
                "0.35,2.5",
                "--reid-patience-candidates",
                "0,4",
                "--reid-gate-candidates",
                "0.1,0.3",
                "--out",
                &tuned_path,
            ],
        ]
        .concat(),
    ));
    let rows = table_rows(&stdout);
    let mut grid = Vec::new();
    for det in [0.5, 0.6, 0.7] {
        for track in [0.1, 0.3] {
            for min_hits in [1.0, 2.0] {
                for patience in [1.0, 3.0] {
                    for match_dist in [1.0, 1.5] {
                        for measure_std in [0.15, 0.5] {
                            for look_weight in [0.0, 8.0] {
                                for look_gate in [0.35, 2.5] {
                                    for [reid_patience, reid_gate] in
                                        [[0.0, 0.1], [0.0, 0.3], [4.0, 0.1], [4.0, 0.3]]
                                    {
                                        grid.push([
                                            det,
                                            track,
                                            0.3,
                                            min_hits,
                                            patience,
                                            match_dist,
                                            9.21,
                                            measure_std,
                                            1.0,
                                            0.5,
                                            1.0,
                                            look_weight,
                                            look_gate,
                                            reid_patience,
                                            reid_gate,
                                        ]);
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    assert_eq!(
        rows.iter().map(|r| r.config).collect::<Vec<_>>(),
        grid,
        "{stdout}"
    );
    // The best IDF1, then MOTA; on a tie the earlier candidate stays.
    let mut best = &rows[0];
    for row in &rows[1..] {
        if (row.idf1, row.mota) > (best.idf1, best.mota) {
            best = row;
        }
    }
    let stored = read_tracker_config(&tuned, None).unwrap();
    assert_eq!(stored.kind(), TrackerKind::SortHeatmap);
    let knob = |name| stored.knob(name).unwrap();
    assert_eq!(
        [
            knob("det_thresh"),
            knob("track_thresh"),
            knob("nms_dist"),
            knob("min_hits"),
            knob("inactive_patience"),
            knob("match_dist"),
            knob("gate_chi2"),
            knob("measure_std"),
            knob("accel_std"),
            knob("edge_margin"),
            knob("report_coasting"),
            knob("look_weight"),
            knob("look_gate"),
            knob("reid_patience"),
            knob("reid_gate")
        ],
        best.config,
        "{stdout}"
    );
    assert!(best.idf1 > 50.0, "the bundled model tracks: {stdout}");
    // The grid replays one recorded model pass; tracking live with the stored thresholds
    // scores what the table said.
    let pred = dir.path().join("pred");
    let pred_path = s(&pred);
    ok(mcmot(
        &[
            &["track", "--model", &tuned_path][..],
            &sequence,
            &["--out", &pred_path],
        ]
        .concat(),
    ));
    let scores: serde_json::Value = serde_json::from_str(&ok(mcmot(&[
        "eval",
        "--data",
        &s(&data),
        "--pred",
        &s(&pred),
        "--split",
        "all",
        "--json",
    ])))
    .unwrap();
    let live = &scores["bev"]["1.0"];
    for (field, tuned) in [("idf1", best.idf1), ("mota", best.mota)] {
        let live = 100.0 * live[field].as_f64().unwrap();
        assert!(
            (live - tuned).abs() < 0.051,
            "{field}: {live} live vs {tuned} in {stdout}"
        );
    }
    // Everything else is the input checkpoint's.
    let (before, before_meta) = read_tensors(&model).unwrap();
    let (after, after_meta) = read_tensors(&tuned).unwrap();
    assert_eq!(
        before.keys().collect::<Vec<_>>(),
        after.keys().collect::<Vec<_>>()
    );
    for (name, tensor) in &before {
        assert!(tensor.equal(&after[name]), "{name} changed");
    }
    assert_eq!(before_meta["mcmot_config"], after_meta["mcmot_config"]);

    for (flag, value, field) in [
        ("--candidates", "1.5", "det_thresh"),
        ("--track-candidates", "1.5", "track_thresh"),
        ("--min-hits-candidates", "0", "min_hits"),
        ("--match-dist-candidates", "0", "match_dist"),
        ("--gate-chi2-candidates", "0", "gate_chi2"),
        ("--measure-std-candidates", "0", "measure_std"),
        ("--accel-std-candidates", "0", "accel_std"),
        ("--edge-margin-candidates", "inf", "edge_margin"),
        ("--report-coasting-candidates", "1.5", "report_coasting"),
        ("--look-weight-candidates", "inf", "look_weight"),
        ("--look-gate-candidates", "0", "look_gate"),
        ("--reid-gate-candidates", "0", "reid_gate"),
        ("--extra-data", "no/such/dataset", "no/such/dataset"),
    ] {
        let bad = mcmot(&[
            "tune",
            "--model",
            &model_path,
            "--data",
            &data_path,
            flag,
            value,
        ]);
        assert!(!bad.status.success());
        let message = String::from_utf8_lossy(&bad.stderr);
        assert!(
            message.contains(&format!("`{flag}`")) && message.contains(field),
            "{message}"
        );
    }
}

/// Renders `frames` frames of the bundled scene with `seed` into `dir/name`.
fn sequence(dir: &Path, name: &str, seed: &str) -> String {
    let path = dir.join(name).to_str().unwrap().to_owned();
    ok(mcmot(&[
        "synth",
        "--scene",
        "configs/scenes/wildtrack.toml",
        "--out",
        &path,
        "--frames",
        "6",
        "--people",
        "8",
        "--seed",
        seed,
    ]));
    path
}

#[test]
fn extra_sequences_score_each_candidate_by_the_mean_over_all() {
    let dir = tempfile::tempdir().unwrap();
    let model = common::repo().join("models/default.safetensors");
    let model = model.to_str().unwrap();
    let (a, b) = (
        sequence(dir.path(), "a", "5"),
        sequence(dir.path(), "b", "6"),
    );
    let out = dir.path().join("tuned.safetensors");
    let table = |data: &str, extra: &[&str]| {
        let mut args = vec![
            "tune",
            "--model",
            model,
            "--data",
            data,
            "--split",
            "all",
            "--tracker",
            "sort-heatmap",
            "--candidates",
            "0.5,0.7",
            "--reid-patience-candidates",
            "0,4",
            "--out",
            out.to_str().unwrap(),
        ];
        for e in extra {
            args.extend(["--extra-data", e]);
        }
        table_rows(&ok(mcmot(&args)))
    };
    let (alone_a, alone_b, both) = (table(&a, &[]), table(&b, &[]), table(&a, &[&b]));
    assert_eq!(both.len(), 4);
    for ((a, b), both) in alone_a.iter().zip(&alone_b).zip(&both) {
        assert_eq!(a.config, both.config);
        for (one, two, mean) in [(a.idf1, b.idf1, both.idf1), (a.mota, b.mota, both.mota)] {
            // Each table rounds to 0.1 %.
            assert!(
                ((one + two) / 2.0 - mean).abs() <= 0.1,
                "{one} and {two} average to {mean}"
            );
        }
    }
}
