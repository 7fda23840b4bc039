//! `mcmot distill` end to end on a tiny render: the student's checkpoint has the separable
//! backbone and the teacher's neck shapes, keeps every tensor after the backbone bit for bit,
//! stores the teacher's tracker config, and loads; a whole-model fine-tune of it keeps its
//! appearance head; the held-out loss at the lift's samples is reported; a recipe with a
//! geometric knob or a lift weight outside [0, 1] is refused by name.
use mcmot::model::checkpoint::{load, read_config, read_tensors};
use mcmot::model::config::BackboneKind;
use mcmot::track::stored_config::read_tracker_config;

mod common;

fn s(path: &std::path::Path) -> String {
    path.to_str().unwrap().to_string()
}

fn distill(
    recipe: &std::path::Path,
    teacher: &std::path::Path,
    data: &std::path::Path,
    out: &std::path::Path,
) -> std::process::Output {
    common::mcmot(&[
        "distill",
        "--config",
        &s(recipe),
        "--teacher",
        &s(teacher),
        "--data",
        &s(data),
        "--out",
        &s(out),
    ])
}

#[test]
fn a_short_run_swaps_the_body_and_keeps_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    let (data, teacher, out) = (
        dir.path().join("data"),
        dir.path().join("teacher.safetensors"),
        dir.path().join("run"),
    );
    common::render_tiny_scene(&data, 10, 12);
    let config = common::repo().join("configs/model/tiny-bev-heads.toml");
    let made = common::mcmot(&[
        "init",
        "--config",
        &s(&config),
        "--out",
        &s(&teacher),
        "--seed",
        "0",
    ]);
    assert!(made.status.success(), "init: {made:?}");
    let shipped =
        std::fs::read_to_string(common::repo().join("configs/train/distill.toml")).unwrap();
    let recipe = dir.path().join("distill.toml");
    let short = shipped
        .replace("steps = 4000", "steps = 3")
        .replace("validation_frames = 16", "validation_frames = 2");
    std::fs::write(&recipe, &short).unwrap();
    let run = distill(&recipe, &teacher, &data, &out);
    assert!(
        run.status.success(),
        "distill: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let student = out.join("student.safetensors");
    assert_eq!(
        read_config(&student).unwrap().backbone.kind,
        BackboneKind::Separable
    );
    let (before, _) = read_tensors(&teacher).unwrap();
    let (after, _) = read_tensors(&student).unwrap();
    for (name, tensor) in &before {
        if name.starts_with("backbone.0.body.") {
            assert!(!after.contains_key(name), "{name} is the teacher's body");
        } else if name.starts_with("backbone.0.neck.") {
            assert_eq!(
                after[name].size(),
                tensor.size(),
                "{name}: the neck keeps its shape"
            );
        } else {
            assert!(after[name].equal(tensor), "{name} changed");
        }
    }
    assert!(after
        .keys()
        .any(|k| k.starts_with("backbone.0.body.blocks.")));
    assert_eq!(
        read_tracker_config(&student, None).unwrap(),
        read_tracker_config(&teacher, None).unwrap()
    );
    load(&student, tch::Device::Cpu).unwrap();
    let log = std::fs::read_to_string(out.join("distill-log.jsonl")).unwrap();
    assert_eq!(log.lines().count(), 3);
    fine_tune_keeps_the_appearance_head(dir.path(), &data, &student);

    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("at the lift's samples"), "{stdout}");
    std::fs::write(
        &recipe,
        short.replace("lift_weight = 0.0", "lift_weight = 1.5"),
    )
    .unwrap();
    let refused = distill(&recipe, &teacher, &data, &dir.path().join("refused"));
    assert!(!refused.status.success());
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("lift_weight"), "{stderr}");

    std::fs::write(
        &recipe,
        format!("{short}calibration_noise_px = [1.0, 2.0]\n"),
    )
    .unwrap();
    let refused = distill(&recipe, &teacher, &data, &out);
    assert!(!refused.status.success());
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("augment"), "{stderr}");
}

/// Two whole-model steps from the student, with a recipe whose model (the student's config
/// file) has no appearance head: the student's head is kept, unchanged.
fn fine_tune_keeps_the_appearance_head(
    dir: &std::path::Path,
    data: &std::path::Path,
    student: &std::path::Path,
) {
    let tiny = std::fs::read_to_string(common::repo().join("configs/model/tiny-bev.toml")).unwrap();
    let model = dir.join("tiny-bev-separable.toml");
    std::fs::write(
        &model,
        tiny.replace("kind = \"light\"", "kind = \"separable\""),
    )
    .unwrap();
    let overfit =
        std::fs::read_to_string(common::repo().join("configs/train/tiny-overfit.toml")).unwrap();
    let recipe = dir.join("fine-tune.toml");
    let fine_tune = overfit
        .replace(
            "model = \"../model/tiny-train.toml\"",
            &format!("model = {:?}", s(&model)),
        )
        .replace("steps = 1200", "steps = 2")
        .replace("validate_every = 300", "validate_every = 2");
    std::fs::write(&recipe, fine_tune).unwrap();
    let out = dir.join("fine-tune");
    let run = common::mcmot(&[
        "train",
        "--config",
        &s(&recipe),
        "--data",
        &s(data),
        "--init",
        &s(student),
        "--out",
        &s(&out),
    ]);
    assert!(
        run.status.success(),
        "train: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let tuned = out.join("latest.safetensors");
    assert!(read_config(&tuned).unwrap().appearance.is_some());
    let (before, _) = read_tensors(student).unwrap();
    let (after, _) = read_tensors(&tuned).unwrap();
    let head: Vec<_> = before
        .keys()
        .filter(|k| k.starts_with("appearance."))
        .collect();
    assert!(!head.is_empty());
    for name in head {
        assert!(after[name].equal(&before[name]), "{name} changed");
    }
}
