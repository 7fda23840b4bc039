//! A checkpoint says which association its thresholds were tuned for, and every command uses
//! that one unless told otherwise: `mcmot track` with no flags tracks as `mcmot serve` does.
mod common;

use common::{mcmot, repo};
use mcmot::track::stored_config::read_tracker_kind;
use mcmot::track::TrackerKind;
use std::path::Path;

fn ok(output: std::process::Output) -> String {
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).unwrap()
}

fn track(model: &Path, data: &Path, out: &Path, tracker: Option<&str>) -> Vec<u8> {
    let mut args = vec![
        "track",
        "--model",
        model.to_str().unwrap(),
        "--data",
        data.to_str().unwrap(),
        "--split",
        "all",
        "--out",
        out.to_str().unwrap(),
    ];
    if let Some(kind) = tracker {
        args.extend(["--tracker", kind]);
    }
    ok(mcmot(&args));
    std::fs::read(out.join("tracks_bev.csv")).unwrap()
}

#[test]
fn track_and_tune_default_to_the_stored_kind() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    ok(mcmot(&[
        "synth",
        "--scene",
        "configs/scenes/wildtrack.toml",
        "--out",
        data.to_str().unwrap(),
        "--frames",
        "5",
        "--people",
        "8",
        "--seed",
        "31",
    ]));
    let bundled = repo().join("models/default.safetensors");
    assert_eq!(
        read_tracker_kind(&bundled).unwrap(),
        Some(TrackerKind::SortHeatmap),
        "the bundled thresholds were tuned for sort-heatmap"
    );
    let default = track(&bundled, &data, &dir.path().join("default"), None);
    let heatmap = track(
        &bundled,
        &data,
        &dir.path().join("heatmap"),
        Some("sort-heatmap"),
    );
    let queries = track(
        &bundled,
        &data,
        &dir.path().join("queries"),
        Some("queries"),
    );
    assert!(default.len() > 100, "the bundled model tracks people here");
    assert_eq!(default, heatmap, "no flag: the stored sort-heatmap");
    assert_ne!(default, queries, "the flag still chooses");

    // Tuning for another kind stores that kind, and then it is the default.
    let tuned = dir.path().join("tuned.safetensors");
    let stdout = ok(mcmot(&[
        "tune",
        "--model",
        bundled.to_str().unwrap(),
        "--data",
        data.to_str().unwrap(),
        "--split",
        "all",
        "--tracker",
        "sort",
        "--candidates",
        "0.5",
        "--out",
        tuned.to_str().unwrap(),
    ]));
    assert!(stdout.contains(", sort)"), "{stdout}");
    assert_eq!(read_tracker_kind(&tuned).unwrap(), Some(TrackerKind::Sort));
    let tuned_default = track(&tuned, &data, &dir.path().join("tuned-default"), None);
    let tuned_sort = track(&tuned, &data, &dir.path().join("tuned-sort"), Some("sort"));
    assert_eq!(tuned_default, tuned_sort);
}
