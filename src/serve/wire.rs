//! The wire types of the HTTP API (api/openapi.yaml). Cameras are named by id, lengths are
//! metres, boxes `[x1, y1, x2, y2]` are pixels of the camera's calibrated image.
use crate::dataset::{Area, Dataset};
use crate::geometry::{Camera, Cylinder};
use crate::track::{Track, TrackStatus};
use serde::{Deserialize, Serialize};

/// The form fields of `POST /v1/sessions/{id}/frames` beside its image parts, one per camera.
pub const TIMESTEP_FIELD: &str = "timestep";
pub const TIMESTAMP_FIELD: &str = "timestamp";
/// Part names that can never be camera ids.
pub const RESERVED_PARTS: [&str; 2] = [TIMESTEP_FIELD, TIMESTAMP_FIELD];

/// `POST /v1/sessions`: a configured scene by name, or inline cameras with their ground area.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CreateSession {
    /// The id the session is to have (`[A-Za-z0-9_-]`, 1 to 64), unique within the caller's
    /// token; absent: the server makes one. The `x-mcmot-session-id` header may carry it too.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub session_id: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cameras: Option<Vec<InlineCamera>>,
    /// The ground area people walk in, metres; required with inline cameras.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area: Option<Area>,
    /// The calibration's world frame is left-handed (MultiviewX); see `Camera`.
    #[serde(default)]
    pub left_handed_world: bool,
    /// Send downscaled camera frames to `/viewer` with this session's events; the server
    /// must allow it (serve config `viewer_frames`).
    #[serde(default)]
    pub viewer_frames: bool,
}

impl CreateSession {
    /// A session with a dataset's own calibration and area, inline.
    pub fn inline(dataset: &Dataset) -> Self {
        Self {
            session_id: None,
            scene: None,
            cameras: Some(
                dataset
                    .cameras
                    .iter()
                    .map(InlineCamera::from_camera)
                    .collect(),
            ),
            area: Some(dataset.scene.area),
            left_handed_world: dataset.scene.left_handed_world,
            viewer_frames: false,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InlineCamera {
    pub id: String,
    pub width: u32,
    pub height: u32,
    /// Intrinsics, row-major 3×3.
    #[serde(rename = "K")]
    pub k: [[Real; 3]; 3],
    /// OpenCV order k1, k2, p1, p2, k3.
    pub distortion: [Real; 5],
    /// Rodrigues vector of the world-to-camera rotation.
    pub rvec: [Real; 3],
    /// World-to-camera translation, in `units`.
    pub tvec: [Real; 3],
    #[serde(default)]
    pub units: LengthUnit,
}

/// A calibration number. JSON has no NaN or infinity, so encoders that meet one spell it as a
/// string; reading those spellings lets the server reject the value naming its field.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Real {
    Number(f64),
    Spelled(NonFinite),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum NonFinite {
    NaN,
    Infinity,
    #[serde(rename = "-Infinity")]
    NegativeInfinity,
}

impl Real {
    pub fn value(self) -> f64 {
        match self {
            Real::Number(v) => v,
            Real::Spelled(NonFinite::NaN) => f64::NAN,
            Real::Spelled(NonFinite::Infinity) => f64::INFINITY,
            Real::Spelled(NonFinite::NegativeInfinity) => f64::NEG_INFINITY,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum LengthUnit {
    #[default]
    #[serde(rename = "m")]
    Metres,
    #[serde(rename = "cm")]
    Centimetres,
    #[serde(rename = "mm")]
    Millimetres,
}

impl LengthUnit {
    pub fn metres_per_unit(self) -> f64 {
        match self {
            LengthUnit::Metres => 1.0,
            LengthUnit::Centimetres => 0.01,
            LengthUnit::Millimetres => 0.001,
        }
    }

    /// As the API spells it.
    pub fn symbol(self) -> &'static str {
        match self {
            LengthUnit::Metres => "m",
            LengthUnit::Centimetres => "cm",
            LengthUnit::Millimetres => "mm",
        }
    }
}

impl InlineCamera {
    /// The calibration as sent, in metres, for replaying a dataset through the service.
    pub fn from_camera(camera: &Camera) -> Self {
        let k = camera.k;
        Self {
            id: camera.name.clone(),
            width: camera.width,
            height: camera.height,
            k: std::array::from_fn(|r| std::array::from_fn(|c| Real::Number(k[(r, c)]))),
            distortion: camera.distortion.map(Real::Number),
            rvec: [0, 1, 2].map(|i| Real::Number(camera.rvec[i])),
            tvec: [0, 1, 2].map(|i| Real::Number(camera.tvec[i])),
            units: LengthUnit::Metres,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraInfo {
    pub id: String,
    pub width: u32,
    pub height: u32,
}

impl From<&Camera> for CameraInfo {
    fn from(camera: &Camera) -> Self {
        Self {
            id: camera.name.clone(),
            width: camera.width,
            height: camera.height,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionInfo {
    pub session_id: String,
    /// The configured scene it was opened for; absent for inline cameras.
    pub scene: Option<String>,
    pub cameras: Vec<CameraInfo>,
    /// RFC 3339, UTC.
    pub created_at: String,
    /// The last timestep answered; the next must be greater.
    pub last_timestep: Option<i64>,
    /// The last timestep's `timestamp`, seconds; the next must be greater.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_timestamp: Option<f64>,
    pub frames_processed: u64,
    /// Timesteps answered without an image from at least one of its cameras.
    #[serde(default)]
    pub missing_camera_frames: u64,
    pub idle_timeout_s: u64,
    /// The ground area people walk in, metres.
    pub area: Area,
    /// Its events carry downscaled camera frames for viewers.
    pub viewer_frames: bool,
    /// Clients streaming its events now (`GET /v1/sessions/{id}/events`).
    pub viewers: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionList {
    pub sessions: Vec<SessionInfo>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraBox {
    pub camera: String,
    /// Clipped to the image; absent when the cylinder is behind the camera.
    pub bbox: Option<[f64; 4]>,
    /// In front of the camera with at least 25% of the box inside the image (docs/design.md §5).
    pub visible: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackView {
    pub track_id: u64,
    pub status: TrackStatus,
    pub score: f64,
    pub cylinder: Cylinder,
    pub boxes: Vec<CameraBox>,
}

impl TrackView {
    pub fn new(track: &Track, cameras: &[Camera]) -> Self {
        let boxes = cameras
            .iter()
            .map(|camera| {
                let projected = track.cylinder.project(camera);
                CameraBox {
                    camera: camera.name.clone(),
                    bbox: projected.map(|b| b.clipped(camera.width, camera.height).as_array()),
                    visible: track.cylinder.visible_box(camera).is_some(),
                }
            })
            .collect();
        Self {
            track_id: track.id,
            status: track.status,
            score: track.score,
            cylinder: track.cylinder,
            boxes,
        }
    }

    /// The tracker's view of an answered track, for code shared with offline tracking.
    pub fn to_track(&self) -> Track {
        Track {
            id: self.track_id,
            status: self.status,
            score: self.score,
            cylinder: self.cylinder,
            inactive_steps: 0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    pub decode: f64,
    pub model: f64,
    pub track: f64,
}

/// `POST /v1/sessions/{id}/frames`: every live track after this timestep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameAnswer {
    pub timestep: i64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timestamp: Option<f64>,
    /// The cameras whose images this timestep had, in the session's order; the tracks'
    /// boxes are still projected into every camera.
    pub cameras_used: Vec<String>,
    pub tracks: Vec<TrackView>,
    pub timings_ms: Timings,
}

/// `GET /v1/sessions/{id}/tracks`: the live tracks, every status, as last answered.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackState {
    pub session_id: String,
    pub timestep: Option<i64>,
    pub tracks: Vec<TrackView>,
}

/// `GET /v1/sessions/{id}/events`: one per answered timestep (the first is the state at
/// connecting), with every live track and, for sessions that asked, each camera's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimestepEvent {
    pub session_id: String,
    pub timestep: Option<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timestamp: Option<f64>,
    /// The cameras that timestep had (`FrameAnswer::cameras_used`); empty before the first.
    #[serde(default)]
    pub cameras_used: Vec<String>,
    pub tracks: Vec<TrackView>,
    /// Empty unless the session has `viewer_frames`.
    pub frames: Vec<CameraFrame>,
}

/// One camera's image of a timestep, downscaled for viewing; its boxes stay in calibration
/// pixels (`CameraInfo` width and height).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraFrame {
    pub camera: String,
    pub width: u32,
    pub height: u32,
    /// The JPEG file, base64.
    pub jpeg_base64: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneInfo {
    pub name: String,
    pub cameras: Vec<CameraInfo>,
    pub area: Area,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneList {
    pub scenes: Vec<SceneInfo>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Health {
    pub status: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Readiness {
    pub status: String,
    pub model: String,
    pub worker_alive: bool,
}
