//! `mcmot tune --knobs-from`: the knobs without candidates come from another checkpoint's
//! stored tracker config, not the tuned model's own (a student tuned at its teacher's
//! knobs); a missing file is refused by its flag.
mod common;

use mcmot::track::stored_config::read_tracker_config;
use std::path::Path;

fn s(path: &Path) -> String {
    path.to_str().unwrap().to_string()
}

#[test]
fn the_other_checkpoints_knobs_are_kept_and_the_threshold_tuned() {
    let dir = tempfile::tempdir().unwrap();
    let model = common::repo().join("models/default.safetensors");
    let (data, teacher, tuned) = (
        dir.path().join("data"),
        dir.path().join("teacher.safetensors"),
        dir.path().join("tuned.safetensors"),
    );
    common::render_tiny_scene(&data, 4, 6);
    let tune = |extra: &[&str]| {
        let mut args = vec![
            "tune".to_string(),
            "--model".to_string(),
            s(&model),
            "--data".to_string(),
            s(&data),
            "--split".to_string(),
            "all".to_string(),
            "--tracker".to_string(),
            "sort-heatmap".to_string(),
        ];
        args.extend(extra.iter().map(|a| a.to_string()));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        common::mcmot(&args)
    };
    // A "teacher" whose stored knobs differ from the bundled model's.
    let made = tune(&[
        "--candidates",
        "0.7",
        "--patience-candidates",
        "2",
        "--out",
        &s(&teacher),
    ]);
    assert!(made.status.success(), "{made:?}");
    let run = tune(&[
        "--knobs-from",
        &s(&teacher),
        "--candidates",
        "0.5",
        "--out",
        &s(&tuned),
    ]);
    assert!(run.status.success(), "{run:?}");
    let expected = read_tracker_config(&teacher, None)
        .unwrap()
        .with_overrides(Some(0.5), None, None)
        .unwrap();
    let got = read_tracker_config(&tuned, None).unwrap();
    assert_eq!(got, expected);
    assert_ne!(got, read_tracker_config(&model, None).unwrap());

    let missing = tune(&["--knobs-from", &s(&dir.path().join("absent.safetensors"))]);
    assert!(!missing.status.success());
    let stderr = String::from_utf8_lossy(&missing.stderr);
    assert!(stderr.contains("--knobs-from"), "{stderr}");
}
