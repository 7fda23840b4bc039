//! A dataset seen through some of its cameras, as the model's scene geometry.
use crate::dataset::Dataset;
use crate::model::scene::SceneGeometry;
use anyhow::{Context, Result};

/// The cameras a run looks through: all, or a subset by id (the single-view ablation).
pub fn camera_indices(dataset: &Dataset, ids: Option<&[String]>) -> Result<Vec<usize>> {
    match ids {
        None => Ok((0..dataset.cameras.len()).collect()),
        Some(ids) => ids
            .iter()
            .map(|id| {
                dataset.camera_index(id).with_context(|| {
                    let known: Vec<_> = dataset.cameras.iter().map(|c| c.name.as_str()).collect();
                    format!(
                        "--cameras: unknown camera `{id}` (the dataset has {})",
                        known.join(", ")
                    )
                })
            })
            .collect(),
    }
}

/// The model's view of a dataset through some of its cameras; each camera keeps its own
/// embedding slot (its index in the dataset), so a subset is the same cameras, fewer.
pub fn scene_geometry(dataset: &Dataset, cameras: &[usize]) -> Result<SceneGeometry> {
    Ok(SceneGeometry::with_camera_slots(
        cameras
            .iter()
            .map(|&i| dataset.cameras[i].clone())
            .collect(),
        dataset.scene.area,
        cameras.iter().map(|&i| i as i64).collect(),
    )?)
}
