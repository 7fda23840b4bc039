//! How well a calibration fits a dataset's annotations: in each view, the bottom-centre of a
//! person's annotated box (where the feet meet the ground) against the person's ground
//! position (its positionID, z = 0) projected through that camera. A calibration that puts
//! the world in the wrong place moves every projection away from the feet.
use super::{FrameAnnotation, Grid};
use crate::geometry::{BBox, Camera};
use nalgebra::{Point2, Point3};

/// A box edge within this many pixels of the image border is cut by it.
const BORDER_MARGIN: f64 = 1.0;

/// One annotated foot in one camera and where the calibration puts it, in image pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootPoint {
    pub person_id: i64,
    /// The bottom-centre of the annotated box.
    pub annotated: Point2<f64>,
    /// The person's ground position projected; `None` when it lies behind the camera.
    pub reprojected: Option<Point2<f64>>,
}

impl FootPoint {
    /// Pixels between the annotated and the reprojected foot; `None` behind the camera.
    pub fn error_px(&self) -> Option<f64> {
        self.reprojected
            .map(|p| (p - self.annotated).norm())
            .filter(|e| e.is_finite())
    }
}

/// Whether the border cut the box's left, right or bottom edge: then its bottom-centre is not
/// the feet. A cut top (the head) leaves the feet where they are.
fn feet_cut(bbox: &BBox, camera: &Camera) -> bool {
    bbox.x1 <= BORDER_MARGIN
        || bbox.x2 >= f64::from(camera.width) - BORDER_MARGIN
        || bbox.y2 >= f64::from(camera.height) - BORDER_MARGIN
}

/// The feet of `frame` in camera `index`: every person with a positionID on the grid and a
/// box in that view whose feet the border did not cut.
pub fn foot_points(
    frame: &FrameAnnotation,
    grid: &Grid,
    camera: &Camera,
    index: usize,
) -> Vec<FootPoint> {
    frame
        .persons
        .iter()
        .filter_map(|person| {
            let bbox = person.views.get(index).copied().flatten()?;
            if feet_cut(&bbox, camera) {
                return None;
            }
            let (x, y) = grid.to_world(person.position_id)?;
            Some(FootPoint {
                person_id: person.person_id,
                annotated: Point2::new((bbox.x1 + bbox.x2) / 2.0, bbox.y2),
                reprojected: camera.project(&Point3::new(x, y, 0.0)),
            })
        })
        .collect()
}

/// The error over many feet of one camera (or of all cameras).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReprojectionError {
    /// Mean and median pixel distance over the feet in front of the camera; `None` for none.
    pub mean_px: Option<f64>,
    pub median_px: Option<f64>,
    /// Feet measured (in front of the camera).
    pub feet: usize,
    /// Annotated feet whose ground position the calibration puts behind the camera.
    pub behind_camera: usize,
}

impl ReprojectionError {
    pub fn of<'a>(points: impl IntoIterator<Item = &'a FootPoint>) -> Self {
        let mut behind_camera = 0;
        let mut errors = Vec::new();
        for point in points {
            match point.error_px() {
                Some(error) => errors.push(error),
                None => behind_camera += 1,
            }
        }
        errors.sort_by(f64::total_cmp);
        let n = errors.len();
        let median_px = (n > 0).then(|| {
            if n % 2 == 1 {
                errors[n / 2]
            } else {
                (errors[n / 2 - 1] + errors[n / 2]) / 2.0
            }
        });
        Self {
            mean_px: (n > 0).then(|| errors.iter().sum::<f64>() / n as f64),
            median_px,
            feet: n,
            behind_camera,
        }
    }
}
