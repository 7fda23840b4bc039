//! `mcmot tune`: tries each detection threshold on validation frames, stores the best one in
//! the checkpoint (tensors and model config untouched), and rejects bad candidates.
mod common;

use mcmot::model::checkpoint::read_tensors;
use mcmot::track::stored_config::read_tracker_config;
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

/// (threshold, IDF1 %, MOTA %) of every row of the candidate table.
fn table_rows(stdout: &str) -> Vec<(f64, f64, f64)> {
    stdout
        .lines()
        .filter_map(|line| {
            let v: Vec<f64> = line
                .split_whitespace()
                .map(|f| f.trim_end_matches('%').parse().ok())
                .collect::<Option<_>>()?;
            (v.len() == 3).then(|| (v[0], v[1], v[2]))
        })
        .collect()
}

#[test]
fn stores_the_best_candidate_and_keeps_the_weights() {
    let dir = tempfile::tempdir().unwrap();
    let (data, model, tuned) = (
        dir.path().join("data"),
        dir.path().join("model.safetensors"),
        dir.path().join("tuned.safetensors"),
    );
    let s = |p: &Path| p.to_str().unwrap().to_owned();
    ok(mcmot(&[
        "synth",
        "--out",
        &s(&data),
        "--frames",
        "4",
        "--width",
        "160",
        "--height",
        "90",
        "--people",
        "4",
        "--cameras",
        "C1,C5",
    ]));
    ok(mcmot(&[
        "init",
        "--config",
        "configs/model/tiny-bev.toml",
        "--out",
        &s(&model),
    ]));
    let stdout = ok(mcmot(&[
        "tune",
        "--model",
        &s(&model),
        "--data",
        &s(&data),
        "--split",
        "all",
        "--tracker",
        "sort-heatmap",
        "--candidates",
        "0.05,0.5,0.95",
        "--out",
        &s(&tuned),
    ]));
    let rows = table_rows(&stdout);
    assert_eq!(
        rows.iter().map(|r| r.0).collect::<Vec<_>>(),
        vec![0.05, 0.5, 0.95],
        "{stdout}"
    );
    // The best IDF1, then MOTA; on a tie the earlier candidate stays.
    let mut best = rows[0];
    for row in &rows[1..] {
        if (row.1, row.2) > (best.1, best.2) {
            best = *row;
        }
    }
    let stored = read_tracker_config(&tuned).unwrap();
    assert_eq!(stored.det_thresh, best.0, "{stdout}");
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

    let bad = mcmot(&[
        "tune",
        "--model",
        &s(&model),
        "--data",
        &s(&data),
        "--candidates",
        "1.5",
    ]);
    assert!(!bad.status.success());
    let message = String::from_utf8_lossy(&bad.stderr);
    assert!(
        message.contains("`--candidates`") && message.contains("det_thresh"),
        "{message}"
    );
}
