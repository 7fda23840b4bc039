//! One camera's view of the detections: which confident detections stand in front of a
//! person there, and where the points of the person's body fall in the image. Both the colour
//! looks and the learned appearance's crops sample a body through it, so both skip what an
//! occluder hides in the same way.
use crate::geometry::{BBox, Camera, Cylinder};
use nalgebra::{Point2, Point3};

/// Peaks above this score may hide the people behind them; weaker ones are mostly not people.
const OCCLUDER_SCORE: f64 = 0.5;
/// A stronger peak this close (metres) is the same person twice, not someone in front.
const SAME_PERSON: f64 = 0.5;

/// One camera and the confident detections that may hide others in it.
pub struct CameraView<'a> {
    pub camera: &'a Camera,
    /// (ground position, distance from the camera, box) of each possible occluder.
    occluders: Vec<(&'a Cylinder, f64, BBox)>,
}

impl<'a> CameraView<'a> {
    /// A view per camera of the detections `cylinders` with their `scores`.
    pub fn all(cameras: &'a [Camera], cylinders: &'a [Cylinder], scores: &[f64]) -> Vec<Self> {
        let occluders: Vec<usize> = (0..cylinders.len())
            .filter(|&i| scores[i] > OCCLUDER_SCORE && cylinders[i].is_finite())
            .collect();
        cameras
            .iter()
            .map(|camera| Self::new(camera, &occluders, cylinders))
            .collect()
    }

    fn new(camera: &'a Camera, occluders: &[usize], cylinders: &'a [Cylinder]) -> Self {
        let occluders = occluders
            .iter()
            .filter_map(|&i| {
                let cylinder = &cylinders[i];
                let bbox = cylinder.project(camera)?;
                Some((cylinder, distance_from(camera, cylinder), bbox))
            })
            .collect();
        Self { camera, occluders }
    }

    /// `cylinder` as this camera faces it; `None` when the camera stands inside it.
    pub fn facing(&self, cylinder: &Cylinder) -> Option<Facing<'_>> {
        let centre = self.camera.center();
        let range = distance_from(self.camera, cylinder);
        if range <= cylinder.radius {
            return None;
        }
        let in_front = self
            .occluders
            .iter()
            .filter(|(other, distance, _)| {
                *distance < range && other.ground_distance(cylinder) >= SAME_PERSON
            })
            .map(|(_, _, bbox)| bbox)
            .collect();
        Some(Facing {
            camera: self.camera,
            cylinder: *cylinder,
            across: (
                (centre.y - cylinder.y) / range,
                (cylinder.x - centre.x) / range,
            ),
            in_front,
        })
    }
}

/// A body seen from one camera.
pub struct Facing<'a> {
    camera: &'a Camera,
    cylinder: Cylinder,
    /// Unit vector across the line of sight, on the ground.
    across: (f64, f64),
    /// Boxes of the occluders nearer the camera.
    in_front: Vec<&'a BBox>,
}

impl Facing<'_> {
    /// The pixel of the body's point `across` radii sideways of its axis (across the line of
    /// sight) at `height` of its height, if it lies in front of the camera.
    pub fn project(&self, across: f64, height: f64) -> Option<Point2<f64>> {
        let offset = across * self.cylinder.radius;
        self.camera.project(&Point3::new(
            self.cylinder.x + offset * self.across.0,
            self.cylinder.y + offset * self.across.1,
            height * self.cylinder.height,
        ))
    }

    /// Whether a nearer occluder's box covers `pixel`.
    pub fn hidden(&self, pixel: &Point2<f64>) -> bool {
        self.in_front
            .iter()
            .any(|b| pixel.x >= b.x1 && pixel.x <= b.x2 && pixel.y >= b.y1 && pixel.y <= b.y2)
    }
}

fn distance_from(camera: &Camera, cylinder: &Cylinder) -> f64 {
    let centre = camera.center();
    (cylinder.x - centre.x).hypot(cylinder.y - centre.y)
}
