//! Scene geometry in one world frame, in metres (docs/design.md §4–§5).
pub mod area;
pub mod area_coverage;
pub mod calibration;
pub mod camera;
pub mod cylinder;

pub use area::Area;
pub use camera::{Camera, GeometryError};
pub use cylinder::{BBox, Cylinder};
