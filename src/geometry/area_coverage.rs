//! How much of a ground area a camera sees. A camera aimed away from the area, or a
//! calibration in another world frame, shows none of it, and the tracker then finds no one
//! in that camera without saying why.
use super::{Area, Camera};
use nalgebra::Point3;

/// Ground points sampled along each side of the area (a regular grid, borders included).
const SAMPLES_PER_SIDE: usize = 41;

/// The share of the area's ground points (z = 0) that project into the camera's image.
pub fn area_fraction_seen(camera: &Camera, area: &Area) -> f64 {
    let step = |i: usize, from: f64, to: f64| {
        from + (to - from) * i as f64 / (SAMPLES_PER_SIDE - 1) as f64
    };
    let (width, height) = (f64::from(camera.width), f64::from(camera.height));
    let mut seen = 0;
    for i in 0..SAMPLES_PER_SIDE {
        for j in 0..SAMPLES_PER_SIDE {
            let ground = Point3::new(
                step(i, area.xmin, area.xmax),
                step(j, area.ymin, area.ymax),
                0.0,
            );
            let inside = camera
                .project(&ground)
                .is_some_and(|p| (0.0..width).contains(&p.x) && (0.0..height).contains(&p.y));
            seen += usize::from(inside);
        }
    }
    seen as f64 / (SAMPLES_PER_SIDE * SAMPLES_PER_SIDE) as f64
}
