//! A `POST /v1/sessions` body → the session's cameras (metres) and ground area, with every
//! rejection naming the field at fault.
use super::config::ServeConfig;
use super::error::{truncate_echo, ApiError};
use super::limits::SessionLimits;
use super::scenes::SceneCatalog;
use super::wire::{CreateSession, InlineCamera, LengthUnit, RESERVED_PARTS};
use crate::dataset::scene_check::CAMERA_HEIGHTS_M;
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

/// A camera id names an image part and appears in every answer: a short name.
const MAX_CAMERA_ID_CHARS: usize = 64;
/// How much of a client's unknown scene name an error repeats.
const SHOWN_NAME_CHARS: usize = 64;

/// Focal lengths beyond this many image widths are no lens (they would put every point on
/// the principal point).
const MAX_FOCAL_PER_WIDTH: f64 = 100.0;
/// A rotation vector's angle is its norm; beyond a few turns it is a unit mistake, and far
/// beyond it the rotation is not finite.
const MAX_ROTATION_RAD: f64 = 100.0;

pub fn resolve(
    request: CreateSession,
    catalog: &SceneCatalog,
    config: &ServeConfig,
) -> Result<SessionGeometry, ApiError> {
    let limits = SessionLimits::of(config);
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
        (Some(name), None) => configured_scene(&name, request.area, catalog),
        (None, Some(inline)) => {
            let area = inline_area(request.area, &limits)?;
            let cameras = inline_cameras(&inline, request.left_handed_world, &limits)?;
            Ok(SessionGeometry {
                scene: None,
                cameras,
                area,
            })
        }
    }
}

fn configured_scene(
    name: &str,
    area: Option<Area>,
    catalog: &SceneCatalog,
) -> Result<SessionGeometry, ApiError> {
    if area.is_some() {
        return Err(ApiError::invalid(
            "unexpected_field",
            "area",
            "a configured scene has its own area; `area` goes with inline cameras",
        ));
    }
    let scene = catalog.get(name).ok_or_else(|| {
        ApiError::invalid(
            "unknown_scene",
            "scene",
            format!(
                "no scene `{}`; configured: {}",
                shortened(name),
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

/// The ground area inline cameras need: finite, not empty, within `max_area_m`.
fn inline_area(area: Option<Area>, limits: &SessionLimits) -> Result<Area, ApiError> {
    let area = area.ok_or_else(|| {
        ApiError::invalid(
            "missing_field",
            "area",
            "inline cameras need the ground `area` in metres",
        )
    })?;
    if !area.is_valid() {
        return Err(ApiError::invalid(
            "invalid_area",
            "area",
            "needs finite xmin < xmax and ymin < ymax, metres",
        ));
    }
    if let Some(side) = limits.excess_side(&area) {
        return Err(ApiError::invalid(
            "area_too_large",
            "area",
            format!(
                "the area's longer side is {side} m; this service takes at most {} m \
                 (`max_area_m`)",
                limits.max_area_m
            ),
        ));
    }
    Ok(area)
}

/// Inline calibrations → cameras in metres, in a right-handed world.
fn inline_cameras(
    inline: &[InlineCamera],
    left_handed_world: bool,
    limits: &SessionLimits,
) -> Result<Vec<Camera>, ApiError> {
    if inline.is_empty() {
        return Err(ApiError::invalid(
            "invalid_calibration",
            "cameras",
            "at least one camera is needed",
        ));
    }
    if limits.too_many_cameras(inline.len()) {
        return Err(ApiError::invalid(
            "too_many_cameras",
            "cameras",
            format!(
                "{} cameras; this service takes at most {} a session (`max_cameras`)",
                inline.len(),
                limits.max_cameras
            ),
        ));
    }
    let mut cameras = Vec::with_capacity(inline.len());
    for (index, camera) in inline.iter().enumerate() {
        check_id(camera, index, &cameras)?;
        check_ranges(camera, index, limits)?;
        let built = build_camera(camera).map_err(|e| calibration_error(index, &e))?;
        check_height(&built, camera.units, index)?;
        cameras.push(if left_handed_world {
            built.in_left_handed_world()
        } else {
            built
        });
    }
    Ok(cameras)
}

/// A camera id names an image part: unique, non-empty, and no other part's name.
fn check_id(camera: &InlineCamera, index: usize, before: &[Camera]) -> Result<(), ApiError> {
    if before.iter().any(|c| c.name == camera.id) {
        return Err(ApiError::invalid(
            "duplicate_camera",
            format!("cameras[{index}].id"),
            format!("camera id `{}` appears twice", camera.id),
        ));
    }
    if camera.id.is_empty()
        || camera.id.chars().count() > MAX_CAMERA_ID_CHARS
        || RESERVED_PARTS.contains(&camera.id.as_str())
    {
        return Err(ApiError::invalid(
            "invalid_calibration",
            format!("cameras[{index}].id"),
            format!(
                "a camera id must have 1 to {MAX_CAMERA_ID_CHARS} characters and not be a \
                 reserved part name"
            ),
        ));
    }
    Ok(())
}

/// A client's text as an error repeats it: at most `SHOWN_NAME_CHARS` characters, so an
/// answer never echoes a large body back.
fn shortened(text: &str) -> String {
    truncate_echo(text, SHOWN_NAME_CHARS).into_owned()
}

/// A restored snapshot's cameras, checked as a new session's inline cameras are: a checksum
/// is no signature, so a forged snapshot brings no camera `POST /v1/sessions` would refuse
/// (a duplicate id would leave the session unable to take a timestep). The field is `body`.
pub fn check_restored_cameras(cameras: &[Camera], limits: &SessionLimits) -> Result<(), ApiError> {
    let inline: Vec<InlineCamera> = cameras.iter().map(InlineCamera::from_camera).collect();
    inline_cameras(&inline, false, limits)
        .map(|_| ())
        .map_err(|e| {
            let field = e.field.unwrap_or_default();
            ApiError::invalid(
                e.code,
                "body",
                format!("the snapshot's {field}: {}", e.message),
            )
        })
}

/// What a real camera's calibration can be: an image of bounded size, focal lengths within a
/// hundred image widths, the principal point near the image, a rotation of a few turns.
fn check_ranges(
    camera: &InlineCamera,
    index: usize,
    limits: &SessionLimits,
) -> Result<(), ApiError> {
    let invalid = |field: &str, message: String| {
        Err(ApiError::invalid(
            "invalid_calibration",
            format!("cameras[{index}].{field}"),
            message,
        ))
    };
    if camera.width == 0 || camera.height == 0 {
        return Ok(()); // `Camera::new` names the empty side.
    }
    if let Some(pixels) = limits.excess_pixels(camera.width, camera.height) {
        return invalid(
            "width",
            format!(
                "{}x{} is {pixels} pixels; this service takes at most {} (`max_image_pixels`)",
                camera.width, camera.height, limits.max_image_pixels
            ),
        );
    }
    let (w, h) = (camera.width as f64, camera.height as f64);
    let k = |r: usize, c: usize| camera.k[r][c].value();
    let max_focal = MAX_FOCAL_PER_WIDTH * w.max(h);
    for (name, value) in [("fx", k(0, 0)), ("fy", k(1, 1))] {
        if !(value.is_finite() && value > 0.0 && value <= max_focal) {
            return invalid(
                "K",
                format!("{name} = {value}: a focal length must be in (0, {max_focal}] pixels"),
            );
        }
    }
    for (name, value, size) in [("cx", k(0, 2), w), ("cy", k(1, 2), h)] {
        if !(value.is_finite() && -size <= value && value <= 2.0 * size) {
            return invalid(
                "K",
                format!("{name} = {value}: the principal point must lie within one image size of the image"),
            );
        }
    }
    let angle = camera
        .rvec
        .iter()
        .map(|v| v.value().powi(2))
        .sum::<f64>()
        .sqrt();
    if !(angle.is_finite() && angle <= MAX_ROTATION_RAD) {
        return invalid(
            "rvec",
            format!("a rotation of {angle} rad; a rotation vector's norm is its angle, at most {MAX_ROTATION_RAD}"),
        );
    }
    Ok(())
}

/// The camera stands where a camera does (`CAMERA_HEIGHTS_M`): a translation in other units
/// than `units` puts it 100 times too high or too low, and the tracker would find no one.
fn check_height(camera: &Camera, units: LengthUnit, index: usize) -> Result<(), ApiError> {
    let height = camera.center().z.abs();
    if CAMERA_HEIGHTS_M.contains(&height) {
        return Ok(());
    }
    Err(ApiError::invalid(
        "invalid_calibration",
        format!("cameras[{index}].units"),
        format!(
            "with tvec in {} the camera stands {height:.3} m above the ground, outside \
             {CAMERA_HEIGHTS_M:?} m: tvec is in other units (set `units` to m, cm or mm)",
            units.symbol()
        ),
    ))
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
