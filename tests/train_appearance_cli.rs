//! `mcmot train-appearance` end to end on a tiny render: the checkpoint it writes has the
//! appearance head, keeps every other tensor of its init, and stores a tracker that reads the
//! embedding with the looks off; a recipe with a bad field is refused by name.
use mcmot::model::checkpoint::{read_config, read_tensors};
use mcmot::track::config::TrackerConfig;
use mcmot::track::stored_config::read_tracker_config;

mod common;

#[test]
fn a_short_run_adds_the_head_and_a_tracker_that_reads_it() {
    let dir = tempfile::tempdir().unwrap();
    let (data, init, out) = (
        dir.path().join("data"),
        dir.path().join("init.safetensors"),
        dir.path().join("run"),
    );
    common::render_tiny_scene(&data, 6, 11);
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let config = common::repo().join("configs/model/tiny-bev.toml");
    let made = common::mcmot(&[
        "init",
        "--config",
        &s(&config),
        "--out",
        &s(&init),
        "--seed",
        "0",
    ]);
    assert!(made.status.success(), "init: {made:?}");
    let shipped =
        std::fs::read_to_string(common::repo().join("configs/train/appearance.toml")).unwrap();
    let recipe = dir.path().join("appearance.toml");
    let short = shipped
        .replace("steps = 2000", "steps = 3")
        .replace("frames = 6", "frames = 2")
        .replace("window = 60", "window = 4");
    std::fs::write(&recipe, &short).unwrap();
    let run = common::mcmot(&[
        "train-appearance",
        "--config",
        &s(&recipe),
        "--init",
        &s(&init),
        "--data",
        &s(&data),
        "--out",
        &s(&out),
    ]);
    assert!(
        run.status.success(),
        "train-appearance: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let checkpoint = out.join("appearance.safetensors");
    assert!(read_config(&checkpoint).unwrap().appearance.is_some());
    let (before, _) = read_tensors(&init).unwrap();
    let (after, _) = read_tensors(&checkpoint).unwrap();
    assert!(after.keys().any(|k| k.starts_with("appearance.")));
    for (name, tensor) in &before {
        assert!(after[name].equal(tensor), "{name} changed");
    }
    let TrackerConfig::SortHeatmap(tracker) = read_tracker_config(&checkpoint, None).unwrap()
    else {
        panic!("a sort-heatmap tracker is stored");
    };
    assert_eq!(tracker.looks.look_weight, 0.0);
    assert_eq!(tracker.looks.reid_patience, 0);
    assert!(tracker.learned.embedding_weight > 0.0);
    let log = std::fs::read_to_string(out.join("appearance-log.jsonl")).unwrap();
    assert_eq!(log.lines().count(), 3);

    std::fs::write(
        &recipe,
        short.replace("temperature = 0.1", "temperature = 0"),
    )
    .unwrap();
    let refused = common::mcmot(&[
        "train-appearance",
        "--config",
        &s(&recipe),
        "--init",
        &s(&init),
        "--data",
        &s(&data),
        "--out",
        &s(&out),
    ]);
    assert!(!refused.status.success());
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("temperature"), "{stderr}");
}
