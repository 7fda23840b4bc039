//! How people look in the camera images: the colours `sort-heatmap` compares to keep each
//! person's id, and the crops the learned appearance embeds (docs/design.md §9).
mod camera_view;
mod frames;
pub mod look;
pub mod view_crops;

pub use frames::Frames;
pub use look::{looks, Look};
pub use view_crops::{view_crops, ViewCrops};
