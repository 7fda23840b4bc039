//! Two people who look alike walk past each other 0.7 m apart in the WILDTRACK rig: the
//! bundled model's default tracker (`mcmot track` with no tracker flag) keeps both ids, one
//! track each from start to end, with no switch.
use mcmot::dataset::SceneConfig;
use mcmot::geometry::Cylinder;
use mcmot::synth::generate::render_frames;
use mcmot::synth::{rendered_cameras, simulate, Person, SynthConfig, SynthFrame};

mod common;

const FRAMES: usize = 16;

/// Person 1 walks +x at y = 7.65 m, person 2 -x at y = 8.35 m, 0.6 m a step (1.2 m/s),
/// passing each other at x = 3 m halfway through; both wear person 1's clothes.
fn crossing(config: &SynthConfig) -> Vec<SynthFrame> {
    let area = SceneConfig::read(&common::scene_config("wildtrack"))
        .unwrap()
        .area;
    let look = simulate(
        &area,
        &SynthConfig {
            people: 1,
            frames: 1,
            ..config.clone()
        },
    )[0]
    .people[0]
        .appearance;
    (0..FRAMES)
        .map(|i| {
            let along = 0.6 * i as f64 - 0.6 * (FRAMES - 1) as f64 / 2.0;
            let person = |id, x: f64, y| Person {
                id,
                cylinder: Cylinder {
                    x,
                    y,
                    height: 1.75,
                    radius: 0.3,
                },
                appearance: look,
            };
            SynthFrame {
                frame: config.frame_number(i),
                people: vec![person(1, 3.0 + along, 7.65), person(2, 3.0 - along, 8.35)],
            }
        })
        .collect()
}

#[test]
fn the_default_tracker_keeps_two_alike_people_apart_as_they_pass() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let scene = SceneConfig::read(&common::scene_config("wildtrack")).unwrap();
    let config = SynthConfig {
        frames: FRAMES,
        seed: 3,
        ..SynthConfig::default()
    };
    let cameras = rendered_cameras(&scene, config.width, config.height).unwrap();
    render_frames(
        &scene,
        &cameras,
        &data,
        &config,
        &crossing(&config),
        2,
        &|| {},
    )
    .unwrap();
    let pred = dir.path().join("pred");
    let (data, pred) = (data.to_str().unwrap(), pred.to_str().unwrap());
    let model = common::repo().join("models/default.safetensors");
    let tracked = common::mcmot(&[
        "track",
        "--model",
        model.to_str().unwrap(),
        "--data",
        data,
        "--split",
        "all",
        "--out",
        pred,
    ]);
    assert!(tracked.status.success(), "track: {tracked:?}");
    let scored = common::mcmot(&[
        "eval", "--data", data, "--pred", pred, "--split", "all", "--json",
    ]);
    assert!(scored.status.success(), "eval: {scored:?}");
    let scores: serde_json::Value = serde_json::from_slice(&scored.stdout).unwrap();
    let bev = &scores["bev"]["1.0"];
    assert_eq!(bev["idsw"].as_f64(), Some(0.0), "{bev}");
    assert!(
        bev["recall"].as_f64().unwrap() >= 0.9,
        "both are tracked throughout: {bev}"
    );
    assert!(bev["idf1"].as_f64().unwrap() >= 0.9, "one id each: {bev}");
}
