//! Shared by the SORT tests that build detections by hand.
use mcmot::geometry::Cylinder;
use mcmot::track::Detection;

/// A person of 1.7 m at ground point (x, y), with no look, motion or embedding.
pub fn detection(score: f64, x: f64, y: f64) -> Detection {
    Detection {
        score,
        cylinder: Cylinder {
            x,
            y,
            height: 1.7,
            radius: 0.3,
        },
        look: None,
        previous: None,
        embedding: None,
    }
}
