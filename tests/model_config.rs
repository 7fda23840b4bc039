//! Model configs: the shipped ones parse and build; bad ones fail naming the field.
mod model_support;

use mcmot::geometry::Area;
use mcmot::model::{Mcmot, ModelConfig, SceneGeometry};
use model_support::*;
use tch::Device;

fn error_of(toml: &str) -> String {
    format!(
        "{:#}",
        ModelConfig::from_toml_str(toml).expect_err("config must be rejected")
    )
}

fn tiny_global_with(from: &str, to: &str) -> String {
    let text =
        std::fs::read_to_string(root().join("configs/model/tiny-global.toml")).expect("config");
    assert!(text.contains(from), "`{from}` is in the config");
    text.replace(from, to)
}

#[test]
fn shipped_configs_parse_and_round_trip_through_json() {
    for name in ["thesis-r50", "small", "tiny-global", "tiny-bev"] {
        let c = config(name);
        assert_eq!(
            ModelConfig::from_json(&c.to_json()).expect("json parses"),
            c,
            "{name}"
        );
    }
    let small = config("small");
    assert_eq!(small.bev().heights, vec![0.2, 0.9, 1.6]);
    assert!(small.queries.count >= 100);
}

#[test]
fn unknown_backbone_is_rejected() {
    let message = error_of(&tiny_global_with(
        "kind = \"resnet18\"",
        "kind = \"resnet99\"",
    ));
    assert!(
        message.contains("resnet99") && message.contains("kind"),
        "{message}"
    );
}

#[test]
fn d_model_not_divisible_by_heads_is_rejected() {
    let message = error_of(&tiny_global_with("heads = 4", "heads = 5"));
    assert!(
        message.contains("`heads`") && message.contains("divisible"),
        "{message}"
    );
}

#[test]
fn zero_queries_are_rejected() {
    let message = error_of(&tiny_global_with("count = 6", "count = 0"));
    assert!(message.contains("`queries.count`"), "{message}");
}

#[test]
fn unknown_fields_and_mismatched_architectures_are_rejected() {
    let message = error_of(&tiny_global_with(
        "dropout = 0.1",
        "dropout = 0.1\nlayers = 3",
    ));
    assert!(message.contains("layers"), "{message}");
    let message = error_of(&tiny_global_with(
        "mode = \"learned\"",
        "mode = \"proposals\"",
    ));
    assert!(message.contains("`queries.mode`"), "{message}");
}

#[test]
fn too_many_proposals_for_the_grid_are_rejected_at_prepare() {
    let model = Mcmot::new(config("tiny-bev"), Device::Cpu).expect("model builds");
    let scene = SceneGeometry::new(corner_cameras(96, 64), Area::new(0.0, 1.0, 0.0, 1.0))
        .expect("valid scene");
    let message = format!(
        "{:#}",
        model.prepare(&scene).expect_err("4 cells < 20 proposals")
    );
    assert!(message.contains("queries.count"), "{message}");
}

#[test]
fn bad_scenes_are_rejected() {
    let cams = corner_cameras(96, 64);
    let message = format!(
        "{}",
        SceneGeometry::new(cams.clone(), Area::new(1.0, 0.0, 0.0, 1.0)).expect_err("empty area")
    );
    assert!(message.contains("`area`"), "{message}");
    let message = format!(
        "{}",
        SceneGeometry::with_camera_slots(cams, Area::new(0.0, 1.0, 0.0, 1.0), vec![0, 0, 1, 2])
            .expect_err("dup")
    );
    assert!(message.contains("`camera_slots`"), "{message}");
    let model = Mcmot::new(config("tiny-global"), Device::Cpu).expect("model builds");
    let scene = SceneGeometry::with_camera_slots(
        corner_cameras(96, 64),
        Area::new(0.0, 1.0, 0.0, 1.0),
        vec![0, 1, 2, 7],
    )
    .expect("valid scene");
    let message = format!("{:#}", model.prepare(&scene).expect_err("slot 7 of 4"));
    assert!(
        message.contains("`camera_slots`") && message.contains("max_cameras"),
        "{message}"
    );
}
