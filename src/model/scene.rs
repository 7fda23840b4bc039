//! What the model needs to know about a session's scene, and everything it derives from the
//! calibration once per session (ground rays, BEV sampling grid) rather than every step.
use super::bev::BevSamplingGrid;
use super::config::Architecture;
use super::position::GroundRays;
use crate::geometry::{Area, Camera};
use tch::Tensor;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SceneError {
    #[error("scene field `{field}`: {message}")]
    Invalid {
        field: &'static str,
        message: String,
    },
}

/// The cameras (in order, with any calibrated resolution) and the ground area.
#[derive(Debug, Clone)]
pub struct SceneGeometry {
    pub cameras: Vec<Camera>,
    /// The bounds of normalized x and y.
    pub area: Area,
    /// Row of the camera embedding each camera uses; cameras keep their identity under
    /// reordering by keeping their slot.
    pub camera_slots: Vec<i64>,
}

impl SceneGeometry {
    /// Slots 0..V in the given order.
    pub fn new(cameras: Vec<Camera>, area: Area) -> Result<Self, SceneError> {
        let slots = (0..cameras.len() as i64).collect();
        Self::with_camera_slots(cameras, area, slots)
    }

    pub fn with_camera_slots(
        cameras: Vec<Camera>,
        area: Area,
        camera_slots: Vec<i64>,
    ) -> Result<Self, SceneError> {
        let invalid = |field, message: String| Err(SceneError::Invalid { field, message });
        if cameras.is_empty() {
            return invalid("cameras", "a scene needs at least one camera".into());
        }
        if !area.is_valid() {
            return invalid(
                "area",
                format!(
                    "needs finite xmin < xmax and ymin < ymax, got {:?}",
                    area.bounds()
                ),
            );
        }
        if camera_slots.len() != cameras.len() {
            return invalid(
                "camera_slots",
                format!("{} slots for {} cameras", camera_slots.len(), cameras.len()),
            );
        }
        let mut seen = camera_slots.clone();
        seen.sort_unstable();
        seen.dedup();
        if seen.len() != camera_slots.len() || camera_slots.iter().any(|&s| s < 0) {
            return invalid(
                "camera_slots",
                format!("must be distinct and non-negative, got {camera_slots:?}"),
            );
        }
        Ok(Self {
            cameras,
            area,
            camera_slots,
        })
    }
}

/// A session's precomputed geometry, built by `Mcmot::prepare`, valid for that model only.
#[derive(Debug)]
pub struct SceneCache {
    /// The architecture of the model that built it: the cached parts differ.
    pub architecture: Architecture,
    /// [height, width] of the images `forward` expects.
    pub image_hw: [i64; 2],
    /// [h, w] of the backbone's feature maps.
    pub feature_hw: [i64; 2],
    pub num_cameras: i64,
    pub area: Area,
    /// [V] int64 camera-embedding rows.
    pub camera_slots: Tensor,
    /// [h·w, d] DETR's sine encoding, when enabled.
    pub sine2d: Option<Tensor>,
    pub ground: Option<GroundRays>,
    pub bev: Option<BevSamplingGrid>,
    /// `bev` models whose embedding head reads colours: where each cell's colour heights
    /// land in each camera's 4×4-pooled image.
    pub colours: Option<BevSamplingGrid>,
    /// The cameras calibrated at the images' size, in order (for reading the images).
    pub cameras: Vec<Camera>,
    /// `bev` models, a timestep that lacks some of the session's cameras (`select_cameras`):
    /// [rows, columns], 1 where one of those it lacks would see the cell. `None` with all.
    pub absent_views: Option<Tensor>,
}

impl SceneCache {
    /// The cache of a timestep that has only the cameras at `present` (indices into
    /// `cameras`, increasing, at least one): the model lifts and pools those alone, each
    /// keeping its camera slot, so the BEV mean is over the cameras that sent a frame.
    pub fn select_cameras(&self, present: &[usize]) -> Result<SceneCache, SceneError> {
        let count = self.cameras.len();
        let ordered = present.windows(2).all(|w| w[0] < w[1]);
        if present.is_empty() || !ordered || present.iter().any(|&i| i >= count) {
            return Err(SceneError::Invalid {
                field: "cameras",
                message: format!(
                    "a timestep needs distinct cameras of the scene's {count}, in order; got {present:?}"
                ),
            });
        }
        let rows: Vec<i64> = present.iter().map(|&i| i as i64).collect();
        let index = Tensor::from_slice(&rows).to_device(self.camera_slots.device());
        let absent: Vec<i64> = (0..count as i64).filter(|i| !rows.contains(i)).collect();
        let absent_views = match &self.bev {
            Some(grid) if !absent.is_empty() => {
                let absent = Tensor::from_slice(&absent).to_device(self.camera_slots.device());
                Some(grid.coverage(&absent))
            }
            _ => None,
        };
        Ok(SceneCache {
            architecture: self.architecture,
            image_hw: self.image_hw,
            feature_hw: self.feature_hw,
            num_cameras: present.len() as i64,
            area: self.area,
            camera_slots: self.camera_slots.index_select(0, &index),
            sine2d: self.sine2d.as_ref().map(Tensor::shallow_clone),
            ground: self.ground.as_ref().map(|g| g.select_cameras(&index)),
            bev: self.bev.as_ref().map(|g| g.select_cameras(&index)),
            colours: self.colours.as_ref().map(|g| g.select_cameras(&index)),
            cameras: present.iter().map(|&i| self.cameras[i].clone()).collect(),
            absent_views,
        })
    }
}
