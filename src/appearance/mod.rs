//! How people look in the camera images: the colours `sort-heatmap` compares to keep each
//! person's id (docs/design.md §9).
pub mod look;

pub use look::{looks, Frames, Look};
