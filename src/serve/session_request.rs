//! A `POST /v1/sessions` body → the session's cameras (metres) and ground area, with every
//! rejection naming the field at fault.
use super::api::{CreateSession, InlineCamera};
use super::error::ApiError;
use super::frames_api::RESERVED_PARTS;
use super::scenes::SceneCatalog;
use crate::dataset::Area;
use crate::geometry::{Camera, GeometryError};
use nalgebra::{Matrix3, Vector3};

/// Where a session's geometry came from and what it is.
#[derive(Debug, Clone)]
pub struct SessionGeometry {
    pub scene: Option<String>,
    pub cameras: Vec<Camera>,
    pub area: Area,
}

pub fn resolve(
    request: CreateSession,
    catalog: &SceneCatalog,
) -> Result<SessionGeometry, ApiError> {
    match (request.scene, request.cameras) {
        (Some(_), Some(_)) => Err(ApiError::invalid(
            "ambiguous_session",
            "scene",
            "give either `scene` or inline `cameras`, not both",
        )),
        (None, None) => Err(ApiError::invalid(
            "missing_field",
            "scene",
            "give a configured `scene` name or inline `cameras` with an `area`",
        )),
        (Some(name), None) => {
            if request.area.is_some() {
                return Err(ApiError::invalid(
                    "unexpected_field",
                    "area",
                    "a configured scene has its own area; `area` goes with inline cameras",
                ));
            }
            let scene = catalog.get(&name).ok_or_else(|| {
                ApiError::invalid(
                    "unknown_scene",
                    "scene",
                    format!(
                        "no scene `{name}`; configured: {}",
                        catalog.names().join(", ")
                    ),
                )
            })?;
            Ok(SessionGeometry {
                scene: Some(scene.name.clone()),
                cameras: scene.cameras.clone(),
                area: scene.area,
            })
        }
        (None, Some(inline)) => {
            let area = request.area.ok_or_else(|| {
                ApiError::invalid(
                    "missing_field",
                    "area",
                    "inline cameras need the ground `area` in metres",
                )
            })?;
            let finite = [area.xmin, area.xmax, area.ymin, area.ymax]
                .iter()
                .all(|v| v.is_finite());
            if !finite || area.xmin >= area.xmax || area.ymin >= area.ymax {
                return Err(ApiError::invalid(
                    "invalid_area",
                    "area",
                    "needs finite xmin < xmax and ymin < ymax, metres",
                ));
            }
            if inline.is_empty() {
                return Err(ApiError::invalid(
                    "invalid_calibration",
                    "cameras",
                    "at least one camera is needed",
                ));
            }
            let mut cameras = Vec::with_capacity(inline.len());
            for (index, camera) in inline.iter().enumerate() {
                if cameras.iter().any(|c: &Camera| c.name == camera.id) {
                    return Err(ApiError::invalid(
                        "duplicate_camera",
                        format!("cameras[{index}].id"),
                        format!("camera id `{}` appears twice", camera.id),
                    ));
                }
                if camera.id.is_empty() || RESERVED_PARTS.contains(&camera.id.as_str()) {
                    return Err(ApiError::invalid(
                        "invalid_calibration",
                        format!("cameras[{index}].id"),
                        "a camera id must be non-empty and not a reserved part name",
                    ));
                }
                let built = build_camera(camera).map_err(|e| calibration_error(index, &e))?;
                cameras.push(if request.left_handed_world {
                    built.in_left_handed_world()
                } else {
                    built
                });
            }
            Ok(SessionGeometry {
                scene: None,
                cameras,
                area,
            })
        }
    }
}

fn build_camera(camera: &InlineCamera) -> Result<Camera, GeometryError> {
    let k = Matrix3::from_fn(|r, c| camera.k[r][c].value());
    let scale = camera.units.metres_per_unit();
    Camera::new(
        camera.id.clone(),
        k,
        camera.distortion.map(|v| v.value()),
        Vector3::from_fn(|i, _| camera.rvec[i].value()),
        Vector3::from_fn(|i, _| camera.tvec[i].value() * scale),
        camera.width,
        camera.height,
    )
}

fn calibration_error(index: usize, error: &GeometryError) -> ApiError {
    let field = match error {
        GeometryError::NonFinite { field, .. } | GeometryError::BadImageSize { field, .. } => {
            *field
        }
        GeometryError::SingularIntrinsics { .. } => "K",
    };
    ApiError::invalid(
        "invalid_calibration",
        format!("cameras[{index}].{field}"),
        error.to_string(),
    )
}
