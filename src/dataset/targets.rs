//! Multi-view 3D targets: one cylinder per person per timestep from its boxes (docs/design.md §5).
use super::{Grid, PersonAnnotation};
use crate::geometry::{BBox, Camera, Cylinder};

/// Height and radius for a person seen in no view but placed by its positionID.
pub const DEFAULT_HEIGHT: f64 = 1.7;
pub const DEFAULT_RADIUS: f64 = 0.3;
/// A box edge within this many pixels of the image border is taken as cut by the border.
const BORDER_MARGIN: f64 = 1.0;

fn touches_border(bbox: &BBox, camera: &Camera) -> bool {
    bbox.x1 <= BORDER_MARGIN
        || bbox.y1 <= BORDER_MARGIN
        || bbox.x2 >= camera.width as f64 - BORDER_MARGIN
        || bbox.y2 >= camera.height as f64 - BORDER_MARGIN
}

/// The mean of the per-view cylinders, preferring views whose box the image border did not
/// cut (a cut box gives a wrong foot or height); else the positionID foot with default h, r;
/// else `None`. Never NaN.
pub fn person_target(
    cameras: &[Camera],
    grid: &Grid,
    person: &PersonAnnotation,
) -> Option<Cylinder> {
    let per_view: Vec<(bool, Cylinder)> = cameras
        .iter()
        .zip(&person.views)
        .filter_map(|(camera, view)| {
            let bbox = view.as_ref()?;
            let cylinder = Cylinder::from_box(camera, bbox)?;
            Some((touches_border(bbox, camera), cylinder))
        })
        .collect();
    let whole: Vec<Cylinder> = per_view
        .iter()
        .filter(|(cut, _)| !cut)
        .map(|(_, c)| *c)
        .collect();
    let chosen: Vec<Cylinder> = if whole.is_empty() {
        per_view.iter().map(|(_, c)| *c).collect()
    } else {
        whole
    };
    if let Some(mean) = mean_cylinder(&chosen) {
        return Some(mean);
    }
    let (x, y) = grid.to_world(person.position_id)?;
    Some(Cylinder {
        x,
        y,
        height: DEFAULT_HEIGHT,
        radius: DEFAULT_RADIUS,
    })
}

fn mean_cylinder(cylinders: &[Cylinder]) -> Option<Cylinder> {
    if cylinders.is_empty() {
        return None;
    }
    let n = cylinders.len() as f64;
    let sum = cylinders.iter().fold([0.0; 4], |acc, c| {
        [
            acc[0] + c.x,
            acc[1] + c.y,
            acc[2] + c.height,
            acc[3] + c.radius,
        ]
    });
    let mean = Cylinder {
        x: sum[0] / n,
        y: sum[1] / n,
        height: sum[2] / n,
        radius: sum[3] / n,
    };
    mean.is_finite().then_some(mean)
}
