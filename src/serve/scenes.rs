//! The scenes sessions may name: every scene config in the configured directory that carries
//! its own calibration, loaded once at start-up.
use super::wire::{CameraInfo, SceneInfo};
use crate::dataset::{Area, SceneConfig};
use crate::geometry::Camera;
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, Clone)]
pub struct Scene {
    pub name: String,
    pub cameras: Vec<Camera>,
    pub area: Area,
}

#[derive(Debug, Clone, Default)]
pub struct SceneCatalog {
    scenes: BTreeMap<String, Scene>,
}

impl SceneCatalog {
    /// Scenes without a `calibrations` directory are skipped; a scene whose calibration does
    /// not load stops the start-up.
    pub fn load(dir: &Path) -> Result<Self> {
        let mut scenes = BTreeMap::new();
        let entries = std::fs::read_dir(dir)
            .with_context(|| format!("scenes_dir {}: cannot list it", dir.display()))?;
        let mut files: Vec<_> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        for file in files {
            let config = SceneConfig::read(&file)?;
            if config.calibrations.is_none() {
                tracing::info!(scene = %config.name, "scene has no calibration of its own; not served");
                continue;
            }
            let cameras = config.load_cameras(&config.calibration_root()?)?;
            let a = config.area;
            scenes.insert(
                config.name.clone(),
                Scene {
                    name: config.name,
                    cameras,
                    area: a,
                },
            );
        }
        Ok(Self { scenes })
    }

    pub fn get(&self, name: &str) -> Option<&Scene> {
        self.scenes.get(name)
    }

    pub fn names(&self) -> Vec<&str> {
        self.scenes.keys().map(String::as_str).collect()
    }

    pub fn infos(&self) -> Vec<SceneInfo> {
        self.scenes
            .values()
            .map(|s| SceneInfo {
                name: s.name.clone(),
                cameras: s.cameras.iter().map(CameraInfo::from).collect(),
                area: s.area,
            })
            .collect()
    }
}
