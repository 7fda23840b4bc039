//! Training is deterministic per seed and a stopped run resumes to identical parameters;
//! bad training input gives clear errors.
use common::repo;
use mcmot::train::{TrainConfig, TrainOptions, Trainer};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

mod common;

/// torch's RNG is process-global: a model built by one test while the other trains would draw
/// from the trainer's seeded stream (seen as a flaky resume mismatch on a loaded machine).
static SERIAL: Mutex<()> = Mutex::new(());

fn synth(out: &Path, frames: u32) {
    common::render_tiny_scene(out, frames, 3);
}

/// A copy of the overfit recipe cut down to a few steps.
fn short_recipe(dir: &Path, steps: u64) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("configs/train/tiny-overfit.toml")).unwrap();
    let model = repo().join("configs/model/tiny-train.toml");
    let text = text
        .lines()
        .map(|line| match line.split(" = ").next() {
            Some("model") => format!("model = {:?}", model.display().to_string()),
            Some("steps") => format!("steps = {steps}"),
            Some("validate_every") => "validate_every = 2".to_string(),
            _ => line.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    let path = dir.join("recipe.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// A copy of `recipe` (beside it) that starts from `init`'s weights.
fn recipe_with_init(recipe: &Path, init: &Path) -> PathBuf {
    let text = std::fs::read_to_string(recipe).unwrap();
    let path = recipe.with_file_name("fine-tune.toml");
    std::fs::write(
        &path,
        format!("init = {:?}\n{text}", init.display().to_string()),
    )
    .unwrap();
    path
}

fn options(data: &Path, out: &Path, resume: bool, stop_at: Option<u64>) -> TrainOptions {
    TrainOptions {
        data: data.into(),
        scene: None,
        extra_data: Vec::new(),
        out: out.into(),
        resume,
        stop_at,
        cameras: None,
        progress: false,
        device: tch::Device::Cpu,
    }
}

/// A trainer built from `recipe` and run to the end (or to `stop_at`) with the same options.
fn trained(recipe: &Path, data: &Path, out: &Path, resume: bool, stop_at: Option<u64>) -> Trainer {
    let options = options(data, out, resume, stop_at);
    let mut trainer = Trainer::new(TrainConfig::read(recipe).unwrap(), &options).unwrap();
    trainer.train(&options).unwrap();
    trainer
}

fn parameters(trainer: &Trainer) -> Vec<(String, Vec<f32>)> {
    let mut vars: Vec<_> = trainer
        .model()
        .var_store()
        .variables()
        .into_iter()
        .collect();
    vars.sort_by(|a, b| a.0.cmp(&b.0));
    vars.into_iter()
        .map(|(n, t)| (n, Vec::<f32>::try_from(t.flatten(0, -1)).unwrap()))
        .collect()
}

/// The tiny recipe (3 steps, with `sections` appended) on `frames` frames, run whole and as
/// 2 steps then resumed: both give identical parameters.
fn assert_resumes_exactly(frames: u32, sections: &str) {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    synth(&data, frames);
    let recipe = short_recipe(dir.path(), 3);
    let mut text = std::fs::read_to_string(&recipe).unwrap();
    text.push_str(sections);
    std::fs::write(&recipe, text).unwrap();

    let uninterrupted = trained(&recipe, &data, &dir.path().join("whole"), false, None);
    let parts = dir.path().join("parts");
    drop(trained(&recipe, &data, &parts, false, Some(2)));
    let resumed = trained(&recipe, &data, &parts, true, None);
    for ((name, x), (_, y)) in parameters(&uninterrupted).iter().zip(&parameters(&resumed)) {
        assert_eq!(x, y, "parameter {name} differs after resuming");
    }
}

#[test]
fn a_run_that_leaves_cameras_out_and_mis_calibrates_them_resumes_exactly() {
    assert_resumes_exactly(
        6,
        "\n[augment]\nleave_out_probability = 0.7\ncalibration_noise_px = [1.0, 3.0]\n",
    );
}

#[test]
fn a_run_on_clips_with_gradient_through_time_resumes_exactly() {
    assert_resumes_exactly(
        8,
        "\n[track_queries]\nprobability = 1.0\nclip_frames = 3\nclip_gradient = true\n",
    );
}

#[test]
fn a_resumed_run_equals_an_uninterrupted_one() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    synth(&data, 6);
    let recipe = short_recipe(dir.path(), 4);

    let whole = dir.path().join("whole");
    let uninterrupted = trained(&recipe, &data, &whole, false, None);

    let parts = dir.path().join("parts");
    drop(trained(&recipe, &data, &parts, false, Some(3)));
    let resumed = trained(&recipe, &data, &parts, true, None);

    let (a, b) = (parameters(&uninterrupted), parameters(&resumed));
    assert_eq!(a.len(), b.len());
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert_eq!(x, y, "parameter {name} differs after resuming");
    }
    let log = std::fs::read_to_string(parts.join("log.jsonl")).unwrap();
    let steps: Vec<u64> = log
        .lines()
        .filter_map(|l| {
            serde_json::from_str::<serde_json::Value>(l)
                .ok()?
                .get("step")?
                .as_u64()
        })
        .collect();
    assert_eq!(
        steps,
        [1, 2, 3, 4],
        "every step logged once across the two runs"
    );
    assert!(log.contains("\"lr\"") && log.contains("\"backbone\"") && log.contains("\"heatmap\""));
}

/// A random rig's dataset of its own area and camera count, at the tiny recipe's image size.
fn synth_rig(out: &Path, frames: u32) {
    let status = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(["synth", "--random-rig", "7", "--rig-cameras", "3"])
        .args(["--rig-area", "8x6", "--people", "3", "--seed", "4"])
        .args(["--frames", &frames.to_string(), "--width", "192"])
        .args(["--height", "108", "--out"])
        .arg(out)
        .status()
        .unwrap();
    assert!(status.success());
}

#[test]
fn a_run_on_extra_datasets_draws_from_each_and_resumes_exactly() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let (data, rig) = (dir.path().join("data"), dir.path().join("rig"));
    synth(&data, 6);
    synth_rig(&rig, 6);
    let recipe = short_recipe(dir.path(), 4);
    let run = |out: &Path, resume: bool, stop_at: Option<u64>| {
        let options = TrainOptions {
            extra_data: vec![rig.clone()],
            ..options(&data, out, resume, stop_at)
        };
        let mut trainer = Trainer::new(TrainConfig::read(&recipe).unwrap(), &options).unwrap();
        trainer.train(&options).unwrap();
        trainer
    };
    let whole = dir.path().join("whole");
    let uninterrupted = run(&whole, false, None);
    let parts = dir.path().join("parts");
    drop(run(&parts, false, Some(2)));
    let resumed = run(&parts, true, None);
    for ((name, x), (_, y)) in parameters(&uninterrupted).iter().zip(&parameters(&resumed)) {
        assert_eq!(x, y, "parameter {name} differs after resuming");
    }
    // Both sets' frames were trained on: 4 steps of 2 samples, drawn from 5 + 5 frames.
    let drawn: Vec<u64> = std::fs::read_to_string(whole.join("log.jsonl"))
        .unwrap()
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter_map(|record| record.get("sets").cloned())
        .flat_map(|sets| serde_json::from_value::<Vec<u64>>(sets).unwrap())
        .collect();
    assert_eq!(drawn.len(), 8, "{drawn:?}");
    assert!(drawn.contains(&0) && drawn.contains(&1), "{drawn:?}");
    assert!(drawn.iter().all(|&s| s < 2), "{drawn:?}");

    let missing = dir.path().join("no-such-dataset");
    let options = TrainOptions {
        extra_data: vec![missing],
        ..options(&data, &dir.path().join("bad"), false, None)
    };
    let err = Trainer::new(TrainConfig::read(&recipe).unwrap(), &options)
        .err()
        .unwrap();
    assert!(
        format!("{err:#}").contains("--extra-data")
            && format!("{err:#}").contains("no-such-dataset"),
        "{err:#}"
    );
}

#[test]
fn bad_training_input_is_a_clear_error() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let recipe = short_recipe(dir.path(), 2);
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    std::fs::copy(
        repo().join("configs/scenes/wildtrack.toml"),
        empty.join("scene.toml"),
    )
    .unwrap();
    let copy_calibration = |to: &Path| {
        let status = Command::new("cp")
            .arg("-r")
            .arg(repo().join("configs/scenes/wildtrack/calibrations"))
            .arg(to)
            .status()
            .unwrap();
        assert!(status.success());
    };
    copy_calibration(&empty.join("calibrations"));
    let err = Trainer::new(
        TrainConfig::read(&recipe).unwrap(),
        &options(&empty, &dir.path().join("o"), false, None),
    )
    .err()
    .unwrap();
    assert!(format!("{err:#}").contains("no training frames"), "{err:#}");

    let unknown = dir.path().join("unknown.toml");
    std::fs::write(&unknown, "model = \"no-such-model.toml\"\nsteps = 2\n").unwrap();
    let err = TrainConfig::read(&unknown)
        .unwrap()
        .model_config()
        .unwrap_err();
    assert!(
        format!("{err:#}").contains("field `model`")
            && format!("{err:#}").contains("no-such-model.toml"),
        "{err:#}"
    );

    let zero = dir.path().join("zero.toml");
    std::fs::write(&zero, "model = \"x.toml\"\nsteps = 0\n").unwrap();
    assert!(format!("{:#}", TrainConfig::read(&zero).unwrap_err()).contains("steps"));

    for clip_frames in [1, 9] {
        let clip = dir.path().join("clip.toml");
        std::fs::write(
            &clip,
            format!(
                "model = \"x.toml\"\nsteps = 2\n[track_queries]\nclip_frames = {clip_frames}\n"
            ),
        )
        .unwrap();
        let err = format!("{:#}", TrainConfig::read(&clip).unwrap_err());
        assert!(err.contains("field `track_queries.clip_frames`"), "{err}");
    }

    // A checkpoint of another config cannot be resumed into this one.
    let data = dir.path().join("data");
    synth(&data, 4);
    let global = dir.path().join("global.toml");
    let tiny_global = repo().join("configs/model/tiny-global.toml");
    std::fs::write(
        &global,
        format!(
            "model = {:?}\nsteps = 2\nvalidation_tracker = \"sort-heatmap\"\n",
            tiny_global.display().to_string()
        ),
    )
    .unwrap();
    let err = Trainer::new(
        TrainConfig::read(&global).unwrap(),
        &options(&data, &dir.path().join("o"), false, None),
    )
    .err()
    .unwrap();
    assert!(
        format!("{err:#}").contains("field `validation_tracker`"),
        "{err:#}"
    );

    let out = dir.path().join("run");
    std::fs::create_dir_all(&out).unwrap();
    let status = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(["init", "--config"])
        .arg(repo().join("configs/model/tiny-global.toml"))
        .arg("--out")
        .arg(out.join("latest.safetensors"))
        .status()
        .unwrap();
    assert!(status.success());
    std::fs::write(
        out.join("state.json"),
        r#"{"step": 1, "best_idf1": 0.0, "tracker": {"kind": "queries"}}"#,
    )
    .unwrap();
    let mut trainer = Trainer::new(
        TrainConfig::read(&recipe).unwrap(),
        &options(&data, &out, true, None),
    )
    .unwrap();
    let err = trainer
        .train(&options(&data, &out, true, None))
        .unwrap_err();
    assert!(
        format!("{err:#}").contains("does not fit this config"),
        "{err:#}"
    );

    // Nor can a recipe start from it.
    let fine_tune = recipe_with_init(&recipe, &out.join("latest.safetensors"));
    let err = Trainer::new(
        TrainConfig::read(&fine_tune).unwrap(),
        &options(&data, &dir.path().join("fine"), false, None),
    )
    .err()
    .unwrap();
    assert!(
        format!("{err:#}").contains("field `init`") && format!("{err:#}").contains("does not fit"),
        "{err:#}"
    );
}

#[test]
fn a_recipe_with_init_starts_from_that_checkpoints_weights() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    synth(&data, 4);
    let recipe = short_recipe(dir.path(), 2);
    let first = dir.path().join("first");
    let first_weights = parameters(&trained(&recipe, &data, &first, false, None));

    let fine_tune = recipe_with_init(&recipe, &first.join("latest.safetensors"));
    let started = Trainer::new(
        TrainConfig::read(&fine_tune).unwrap(),
        &options(&data, &dir.path().join("second"), false, None),
    )
    .unwrap();
    assert_eq!(parameters(&started), first_weights);
}
