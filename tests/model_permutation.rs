//! Cameras stay separate: reordering cameras together with their images and embedding slots
//! gives the same detections, in both architectures.
mod model_support;

use mcmot::model::{Mcmot, ModelOutput, SceneGeometry, TrackQueries};
use model_support::*;
use tch::{Device, Kind, Tensor};

fn detect(model: &Mcmot, scene: &SceneGeometry, images: &Tensor) -> ModelOutput {
    let cache = model.prepare(scene).expect("cache builds");
    let tracks = TrackQueries {
        embeddings: Tensor::full([2, 32], 0.3, (Kind::Float, Device::Cpu)),
        cylinders: Tensor::from_slice(&[0.3f32, 0.4, 0.5, 0.5, 0.6, 0.7, 0.4, 0.3]).view([2, 4]),
    };
    tch::no_grad(|| model.forward(images, &cache, &tracks, false)).expect("forward runs")
}

fn assert_same_detections(
    config_name: &str,
    cameras: Vec<mcmot::geometry::Camera>,
    area: mcmot::geometry::Area,
) {
    tch::manual_seed(11);
    let model = Mcmot::new(config(config_name), Device::Cpu).expect("model builds");
    let v = cameras.len() as i64;
    let images = Tensor::rand([v, 3, 64, 96], (Kind::Float, Device::Cpu));
    let scene = SceneGeometry::new(cameras.clone(), area).expect("valid scene");
    let order: Vec<i64> = (0..v).rev().collect();
    let permuted = SceneGeometry::with_camera_slots(
        order.iter().map(|&i| cameras[i as usize].clone()).collect(),
        area,
        order.clone(),
    )
    .expect("valid scene");
    let permuted_images = images.index_select(0, &Tensor::from_slice(&order));
    let a = detect(&model, &scene, &images);
    let b = detect(&model, &permuted, &permuted_images);
    for (x, y) in a.layers.iter().zip(&b.layers) {
        let logits = max_abs_diff(&x.logits, &y.logits);
        let cylinders = max_abs_diff(&x.cylinders, &y.cylinders);
        assert!(
            logits < 1e-5 && cylinders < 1e-5,
            "{config_name}: logits {logits}, cylinders {cylinders}"
        );
    }
    // Without the slots the cameras would swap identities, which the camera embedding notices.
    if config_name == "tiny-global" {
        let unslotted = SceneGeometry::new(permuted.cameras.clone(), area).expect("valid scene");
        let c = detect(&model, &unslotted, &permuted_images);
        assert!(
            max_abs_diff(&a.last().logits, &c.last().logits) > 1e-4,
            "camera embeddings matter"
        );
    }
}

#[test]
fn global_detections_do_not_depend_on_camera_order() {
    let json = scene_json("global_scene.json");
    let mut cams = cameras(&json);
    cams.push(look_at(
        "C3",
        [2.0, -6.0, 3.0],
        [2.0, 1.0, 0.0],
        192,
        128,
        100.0,
    ));
    assert_same_detections("tiny-global", cams, area(&json));
}

#[test]
fn bev_detections_do_not_depend_on_camera_order() {
    let json = scene_json("bev_scene.json");
    assert_same_detections("tiny-bev", cameras(&json), area(&json));
}
