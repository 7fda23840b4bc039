//! People as vertical cylinders on the ground, and their boxes in a camera (docs/design.md §5).
use super::Camera;
use nalgebra::{Point2, Point3, Vector3};
use serde::{Deserialize, Serialize};

/// Points sampled on each rim circle; enough that the box of a 2 m person is exact to < 0.1 px.
pub const RIM_SAMPLES: usize = 32;
/// A projected box counts as visible when at least this share of its area is inside the image.
pub const MIN_VISIBLE_FRACTION: f64 = 0.25;
const BISECTION_STEPS: usize = 50;
/// Re-projection refinements of the box inverse; 8 reach sub-pixel agreement on WILDTRACK.
const REFINE_STEPS: usize = 8;
const MAX_RADIUS: f64 = 5.0;

/// A person: foot centre (x, y) on z = 0, height and radius, all in metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cylinder {
    pub x: f64,
    pub y: f64,
    pub height: f64,
    pub radius: f64,
}

/// An axis-aligned box `[x1, y1, x2, y2]` in pixels, origin top left.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BBox {
    pub x1: f64,
    pub y1: f64,
    pub x2: f64,
    pub y2: f64,
}

impl BBox {
    pub fn width(&self) -> f64 {
        (self.x2 - self.x1).max(0.0)
    }

    pub fn height(&self) -> f64 {
        (self.y2 - self.y1).max(0.0)
    }

    pub fn area(&self) -> f64 {
        self.width() * self.height()
    }

    /// The part of the box inside a `width` × `height` image.
    pub fn clipped(&self, width: u32, height: u32) -> BBox {
        let (w, h) = (width as f64, height as f64);
        BBox {
            x1: self.x1.clamp(0.0, w),
            y1: self.y1.clamp(0.0, h),
            x2: self.x2.clamp(0.0, w),
            y2: self.y2.clamp(0.0, h),
        }
    }

    pub fn intersection(&self, other: &BBox) -> f64 {
        let w = (self.x2.min(other.x2) - self.x1.max(other.x1)).max(0.0);
        let h = (self.y2.min(other.y2) - self.y1.max(other.y1)).max(0.0);
        w * h
    }

    pub fn iou(&self, other: &BBox) -> f64 {
        let inter = self.intersection(other);
        let union = self.area() + other.area() - inter;
        if union > 0.0 {
            inter / union
        } else {
            0.0
        }
    }

    pub fn as_array(&self) -> [f64; 4] {
        [self.x1, self.y1, self.x2, self.y2]
    }
}

impl Cylinder {
    pub fn foot(&self) -> Point3<f64> {
        Point3::new(self.x, self.y, 0.0)
    }

    /// Metres between the two feet on the ground plane.
    pub fn ground_distance(&self, other: &Cylinder) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    pub fn is_finite(&self) -> bool {
        [self.x, self.y, self.height, self.radius]
            .iter()
            .all(|v| v.is_finite())
    }

    /// The bottom and top rim circles, `RIM_SAMPLES` points each.
    pub fn rim_points(&self) -> impl Iterator<Item = Point3<f64>> + '_ {
        (0..RIM_SAMPLES).flat_map(move |i| {
            let angle = std::f64::consts::TAU * i as f64 / RIM_SAMPLES as f64;
            let (dx, dy) = (self.radius * angle.cos(), self.radius * angle.sin());
            [0.0, self.height].map(|z| Point3::new(self.x + dx, self.y + dy, z))
        })
    }

    /// The box bounding the projected rims; `None` if any rim point is behind the camera.
    /// Works for any camera orientation, unlike projecting hand-picked points.
    pub fn project(&self, camera: &Camera) -> Option<BBox> {
        let mut bbox = BBox {
            x1: f64::INFINITY,
            y1: f64::INFINITY,
            x2: f64::NEG_INFINITY,
            y2: f64::NEG_INFINITY,
        };
        for point in self.rim_points() {
            let p = camera.project(&point)?;
            bbox.x1 = bbox.x1.min(p.x);
            bbox.y1 = bbox.y1.min(p.y);
            bbox.x2 = bbox.x2.max(p.x);
            bbox.y2 = bbox.y2.max(p.y);
        }
        Some(bbox)
    }

    /// The clipped box when the visibility rule holds: in front, ≥25% of the box inside.
    pub fn visible_box(&self, camera: &Camera) -> Option<BBox> {
        let full = self.project(camera)?;
        let clipped = full.clipped(camera.width, camera.height);
        let visible = full.area() > 0.0 && clipped.area() >= MIN_VISIBLE_FRACTION * full.area();
        visible.then_some(clipped)
    }

    /// Inverts `project`: foot from the bottom-centre pixel, height from the top-centre ray,
    /// radius by bisection on the box width. The box bottom is the rim's near edge, not the
    /// foot centre, so the estimate is refined by re-projecting until the boxes agree.
    /// `None` when the box does not meet the ground.
    pub fn from_box(camera: &Camera, bbox: &BBox) -> Option<Cylinder> {
        let bottom = Point2::new(0.5 * (bbox.x1 + bbox.x2), bbox.y2);
        let top = Point2::new(0.5 * (bbox.x1 + bbox.x2), bbox.y1);
        let target_bottom = camera.back_project_to_ground(&bottom)?;
        let foot = target_bottom;
        let mut cylinder = Cylinder {
            x: foot.x,
            y: foot.y,
            height: height_from_top_ray(camera, &top, &foot)?,
            radius: 0.0,
        };
        cylinder.radius = radius_for_width(camera, &cylinder, bbox.width())?;
        for _ in 0..REFINE_STEPS {
            let predicted = cylinder.project(camera)?;
            let predicted_bottom = Point2::new(0.5 * (predicted.x1 + predicted.x2), predicted.y2);
            let predicted_top = Point2::new(0.5 * (predicted.x1 + predicted.x2), predicted.y1);
            let shift = target_bottom - camera.back_project_to_ground(&predicted_bottom)?;
            let foot = cylinder.foot();
            let height_error = height_from_top_ray(camera, &top, &foot)?
                - height_from_top_ray(camera, &predicted_top, &foot)?;
            cylinder.x += shift.x;
            cylinder.y += shift.y;
            cylinder.height += height_error;
            cylinder.radius = radius_for_width(camera, &cylinder, bbox.width())?;
        }
        (cylinder.is_finite() && cylinder.height > 0.0).then_some(cylinder)
    }
}

/// The radius whose projected box has the given width, by bisection (width grows with r).
fn radius_for_width(camera: &Camera, cylinder: &Cylinder, width: f64) -> Option<f64> {
    let width_at = |radius: f64| {
        Cylinder {
            radius,
            ..*cylinder
        }
        .project(camera)
        .map(|b| b.width())
    };
    // A radius so large that the rim passes behind the camera counts as too wide.
    if width_at(MAX_RADIUS).is_some_and(|w| w < width) {
        return None;
    }
    let (mut lo, mut hi) = (0.0, MAX_RADIUS);
    for _ in 0..BISECTION_STEPS {
        let mid = 0.5 * (lo + hi);
        match width_at(mid) {
            Some(w) if w < width => lo = mid,
            _ => hi = mid,
        }
    }
    Some(0.5 * (lo + hi))
}

/// Height of the point on the vertical line through `foot` closest to the pixel's viewing ray.
fn height_from_top_ray(camera: &Camera, pixel: &Point2<f64>, foot: &Point3<f64>) -> Option<f64> {
    let (origin, d) = camera.ray(pixel);
    let up = Vector3::z();
    // Closest points of two lines: origin + s·d and foot + t·up.
    let w0 = origin - foot;
    let (a, b, c) = (d.dot(&d), d.dot(&up), up.dot(&up));
    let (dd, e) = (d.dot(&w0), up.dot(&w0));
    let denom = a * c - b * b;
    if denom.abs() < 1e-12 {
        return None;
    }
    let t = (a * e - b * dd) / denom;
    (t.is_finite() && t > 0.0).then_some(t)
}
