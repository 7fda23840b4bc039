//! A session's cameras in a snapshot: the calibration they were built from, rebuilt (and so
//! validated again) through `Camera::new` when the snapshot is read.
use crate::geometry::Camera;
use nalgebra::{Matrix3, Vector3};
use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::sync::Arc;

#[derive(Serialize, Deserialize)]
struct Calibration {
    name: String,
    /// K, row-major.
    k: [f64; 9],
    distortion: [f64; 5],
    rvec: [f64; 3],
    tvec: [f64; 3],
    width: u32,
    height: u32,
    left_handed_world: bool,
}

impl From<&Camera> for Calibration {
    fn from(camera: &Camera) -> Self {
        let k = camera.k;
        Self {
            name: camera.name.clone(),
            k: std::array::from_fn(|i| k[(i / 3, i % 3)]),
            distortion: camera.distortion,
            rvec: [camera.rvec.x, camera.rvec.y, camera.rvec.z],
            tvec: [camera.tvec.x, camera.tvec.y, camera.tvec.z],
            width: camera.width,
            height: camera.height,
            left_handed_world: camera.left_handed_world,
        }
    }
}

impl Calibration {
    fn into_camera(self) -> Result<Camera, crate::geometry::GeometryError> {
        let camera = Camera::new(
            self.name,
            Matrix3::from_row_slice(&self.k),
            self.distortion,
            Vector3::from(self.rvec),
            Vector3::from(self.tvec),
            self.width,
            self.height,
        )?;
        Ok(if self.left_handed_world {
            camera.in_left_handed_world()
        } else {
            camera
        })
    }
}

pub fn serialize<S: Serializer>(
    cameras: &Arc<Vec<Camera>>,
    serializer: S,
) -> Result<S::Ok, S::Error> {
    let calibrations: Vec<Calibration> = cameras.iter().map(Calibration::from).collect();
    calibrations.serialize(serializer)
}

pub fn deserialize<'de, D: Deserializer<'de>>(
    deserializer: D,
) -> Result<Arc<Vec<Camera>>, D::Error> {
    let calibrations = Vec::<Calibration>::deserialize(deserializer)?;
    let cameras = calibrations
        .into_iter()
        .map(|c| c.into_camera().map_err(D::Error::custom))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Arc::new(cameras))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::SceneConfig;
    use std::path::Path;

    #[derive(Serialize, Deserialize)]
    struct Wrapped(#[serde(with = "super")] Arc<Vec<Camera>>);

    #[test]
    fn cameras_come_back_equal_in_both_handednesses() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let scene = SceneConfig::read(&root.join("configs/scenes/wildtrack.toml")).unwrap();
        let mut cameras = scene
            .load_cameras(&scene.calibration_root().unwrap())
            .unwrap();
        cameras[1] = cameras[1].clone().in_left_handed_world();
        let mut bytes = Vec::new();
        ciborium::into_writer(&Wrapped(Arc::new(cameras.clone())), &mut bytes).unwrap();
        let Wrapped(back) = ciborium::from_reader(bytes.as_slice()).unwrap();
        assert_eq!(*back, cameras);
    }
}
