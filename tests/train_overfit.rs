//! The overfit test: on a tiny synthetic scene (2 cameras, 3 people who stay in view, 10 frames,
//! the tiny `bev` model) training drives the loss down and the tracker then reproduces the
//! training sequence (BEV, 1 m) with IDF1 ≥ 0.95.
use mcmot::dataset::Split;
use mcmot::eval::dataset_eval::score_bev;
use mcmot::model::checkpoint;
use mcmot::track::offline::OfflineRun;
use mcmot::track::stored_config::read_tracker_config;
use mcmot::track::TrackerKind;
use mcmot::train::trainer::{BEST, LOG};
use mcmot::train::{TrainConfig, TrainOptions, Trainer};
use std::path::PathBuf;
use std::process::Command;

#[test]
fn training_overfits_a_tiny_scene_and_the_tracker_reproduces_it() {
    // One thread: the same float reductions, hence the same trajectory, on every machine.
    tch::set_num_threads(1);
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let status = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args([
            "synth",
            "--frames",
            "10",
            "--seed",
            "5",
            "--people",
            "3",
            "--cameras",
            "C1,C5",
        ])
        .args(["--width", "192", "--height", "108", "--out"])
        .arg(&data)
        .current_dir(&repo)
        .status()
        .unwrap();
    assert!(status.success());

    let out = dir.path().join("run");
    let options = TrainOptions {
        data: data.clone(),
        scene: None,
        extra_data: Vec::new(),
        out: out.clone(),
        resume: false,
        stop_at: None,
        cameras: None,
        progress: false,
        device: tch::Device::Cpu,
    };
    let config = TrainConfig::read(&repo.join("configs/train/tiny-overfit.toml")).unwrap();
    let mut trainer = Trainer::new(config, &options).unwrap();
    trainer.train(&options).unwrap();
    trainer.choose_det_thresh(&out.join(BEST)).unwrap();

    let losses: Vec<f64> = std::fs::read_to_string(out.join(LOG))
        .unwrap()
        .lines()
        .filter_map(|l| {
            serde_json::from_str::<serde_json::Value>(l)
                .ok()?
                .get("losses")?
                .get("loss")?
                .as_f64()
        })
        .collect();
    let tail = &losses[losses.len() - 50..];
    let late = tail.iter().sum::<f64>() / tail.len() as f64;
    assert!(
        late < 0.25 * losses[0],
        "loss {} at the start, {late} at the end",
        losses[0]
    );

    let model = checkpoint::load(&out.join(BEST), tch::Device::Cpu).unwrap();
    let dataset = mcmot::dataset::Dataset::open(&data, None).unwrap();
    let run = OfflineRun {
        model: &model,
        dataset: &dataset,
        split: Split::Train,
        cameras: vec![0, 1],
        config: read_tracker_config(&out.join(BEST), Some(TrackerKind::Queries)).unwrap(),
        progress: false,
    };
    let rows = run.run().unwrap();
    let metrics = score_bev(&dataset, Split::Train, &rows, 1.0)
        .unwrap()
        .metrics();
    assert!(
        metrics.idf1 >= 0.95,
        "IDF1 {} on the training sequence",
        metrics.idf1
    );
}
