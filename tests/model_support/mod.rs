//! Shared helpers of the model tests: fixtures from scripts/model_parity.py and tiny configs.
#![allow(dead_code)] // each test binary uses a different subset

use mcmot::geometry::Camera;
use mcmot::model::checkpoint::read_tensors;
use mcmot::model::ModelConfig;
use nalgebra::{Matrix3, Vector3};
use std::collections::BTreeMap;
use std::path::PathBuf;
use tch::Tensor;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn fixture(name: &str) -> PathBuf {
    root().join("tests/fixtures/model").join(name)
}

pub fn config(name: &str) -> ModelConfig {
    ModelConfig::from_file(&root().join("configs/model").join(format!("{name}.toml")))
        .expect("config parses")
}

pub fn tensors(name: &str) -> BTreeMap<String, Tensor> {
    read_tensors(&fixture(name)).expect("fixture reads").0
}

pub fn scene_json(name: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(fixture(name)).expect("fixture exists"))
        .expect("valid json")
}

pub fn cameras(scene: &serde_json::Value) -> Vec<Camera> {
    let numbers = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .expect("array")
            .iter()
            .flat_map(|x| match x.as_array() {
                Some(row) => row
                    .iter()
                    .map(|y| y.as_f64().expect("number"))
                    .collect::<Vec<_>>(),
                None => vec![x.as_f64().expect("number")],
            })
            .collect()
    };
    scene["cameras"]
        .as_array()
        .expect("cameras")
        .iter()
        .map(|c| {
            let k = numbers(&c["K"]);
            let d = numbers(&c["distortion"]);
            let r = numbers(&c["rvec"]);
            let t = numbers(&c["tvec"]);
            Camera::new(
                c["name"].as_str().expect("name"),
                Matrix3::from_row_slice(&k),
                [d[0], d[1], d[2], d[3], d[4]],
                Vector3::new(r[0], r[1], r[2]),
                Vector3::new(t[0], t[1], t[2]),
                c["width"].as_u64().expect("width") as u32,
                c["height"].as_u64().expect("height") as u32,
            )
            .expect("valid camera")
        })
        .collect()
}

pub fn area(scene: &serde_json::Value) -> mcmot::geometry::Area {
    let a: Vec<f64> = scene["area"]
        .as_array()
        .expect("area")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect();
    mcmot::geometry::Area::new(a[0], a[1], a[2], a[3])
}

pub fn max_abs_diff(a: &Tensor, b: &Tensor) -> f64 {
    assert_eq!(a.size(), b.size(), "shapes differ");
    (a - b).abs().max().double_value(&[])
}

/// A distortion-free camera at `eye` looking at `target`, world z up.
pub fn look_at(
    name: &str,
    eye: [f64; 3],
    target: [f64; 3],
    width: u32,
    height: u32,
    focal: f64,
) -> Camera {
    let eye = Vector3::from(eye);
    let forward = (Vector3::from(target) - eye).normalize();
    let right = forward.cross(&Vector3::z()).normalize();
    let down = forward.cross(&right);
    let rotation = Matrix3::from_rows(&[right.transpose(), down.transpose(), forward.transpose()]);
    let rvec = nalgebra::Rotation3::from_matrix_unchecked(rotation).scaled_axis();
    let k = Matrix3::new(
        focal,
        0.0,
        width as f64 / 2.0,
        0.0,
        focal,
        height as f64 / 2.0,
        0.0,
        0.0,
        1.0,
    );
    Camera::new(name, k, [0.0; 5], rvec, -(rotation * eye), width, height).expect("valid camera")
}

/// Four cameras at the corners of a square area, 3 m up, looking at its centre.
pub fn corner_cameras(width: u32, height: u32) -> Vec<Camera> {
    [[-6.0, -6.0], [6.0, -6.0], [6.0, 6.0], [-6.0, 6.0]]
        .iter()
        .enumerate()
        .map(|(i, [x, y])| {
            look_at(
                &format!("C{}", i + 1),
                [*x, *y, 3.0],
                [0.0, 0.0, 0.5],
                width,
                height,
                width as f64 * 0.6,
            )
        })
        .collect()
}
