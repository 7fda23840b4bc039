//! Shared test helpers: paths to the repo's configs and to `../shared/data`.
#![allow(dead_code)]
use std::path::PathBuf;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn shared_data() -> PathBuf {
    repo().join("..").join("shared").join("data")
}

pub fn scene_config(name: &str) -> PathBuf {
    repo()
        .join("configs")
        .join("scenes")
        .join(format!("{name}.toml"))
}

pub fn wildtrack_cameras() -> Vec<mcmot::geometry::Camera> {
    let scene = mcmot::dataset::SceneConfig::read(&scene_config("wildtrack")).unwrap();
    scene
        .load_cameras(&scene.calibration_root().unwrap())
        .unwrap()
}
