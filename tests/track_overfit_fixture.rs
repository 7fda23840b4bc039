//! The tracker reproduces a tiny synthetic scene (2 cameras, 3 people who stay in view, 10
//! frames) with a committed checkpoint of the tiny `bev` model that was trained on it
//! (scripts/make_overfit_fixture.sh). The checkpoint is fixed, so the outcome does not move with
//! the host's float arithmetic the way a fresh training run's does.
use mcmot::dataset::{Dataset, Split};
use mcmot::eval::dataset_eval::score_bev;
use mcmot::model::checkpoint;
use mcmot::track::offline::OfflineRun;
use mcmot::track::stored_config::read_tracker_config;
use mcmot::track::TrackerKind;

mod common;

#[test]
fn the_overfit_checkpoint_reproduces_its_training_scene() {
    let repo = common::repo();
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    common::render_tiny_scene(&data, 10, 5);

    let fixture = repo.join("tests/fixtures/model/tiny-overfit.safetensors");
    let model = checkpoint::load(&fixture, tch::Device::Cpu).unwrap();
    let dataset = Dataset::open(&data, None).unwrap();
    let run = OfflineRun {
        model: &model,
        dataset: &dataset,
        split: Split::Train,
        cameras: vec![0, 1],
        config: read_tracker_config(&fixture, Some(TrackerKind::Queries)).unwrap(),
        frame_seconds: None,
        progress: false,
    };
    let rows = run.run().unwrap();
    assert!(!rows.is_empty(), "the checkpoint reported no track");
    let metrics = score_bev(&dataset, Split::Train, &rows, 1.0)
        .unwrap()
        .metrics();
    assert!(
        metrics.idf1 >= 0.95,
        "IDF1 {} on the training sequence",
        metrics.idf1
    );
}
