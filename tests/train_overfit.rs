//! Training on a tiny synthetic scene (2 cameras, 3 people who stay in view, 10 frames, the tiny
//! `bev` model) drives the loss down. Only that is asserted: it holds on any host. How well the
//! result tracks moves with the host's float arithmetic (the initial weights already differ
//! between AVX2 and AVX-512 kernels), so the tracking outcome is checked on a committed
//! checkpoint instead (tests/track_overfit_fixture.rs).
use mcmot::train::trainer::LOG;
use mcmot::train::{TrainConfig, TrainOptions, Trainer};

mod common;

/// Enough steps for the loss to fall well below its start; the recipe's full 1200 made the
/// committed fixture (scripts/make_overfit_fixture.sh).
const STEPS: u64 = 300;

#[test]
fn training_on_a_tiny_scene_drives_the_loss_down() {
    tch::set_num_threads(1);
    let repo = common::repo();
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    common::render_tiny_scene(&data, 10, 5);

    let out = dir.path().join("run");
    let options = TrainOptions {
        data,
        scene: None,
        extra_data: Vec::new(),
        out: out.clone(),
        resume: false,
        stop_at: Some(STEPS),
        cameras: None,
        progress: false,
        device: tch::Device::Cpu,
    };
    let mut config = TrainConfig::read(&repo.join("configs/train/tiny-overfit.toml")).unwrap();
    // No validation run: its tracking outcome is not what this test asserts.
    config.validate_every = config.steps + 1;
    let mut trainer = Trainer::new(config, &options).unwrap();
    trainer.train(&options).unwrap();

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
    assert_eq!(losses.len() as u64, STEPS, "one logged loss a step");
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    let (early, late) = (mean(&losses[..10]), mean(&losses[losses.len() - 50..]));
    assert!(
        late < 0.5 * early,
        "loss {early} over the first 10 steps, {late} over the last 50"
    );
}
