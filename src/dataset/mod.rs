//! Datasets in the WILDTRACK format (docs/design.md §6), for WILDTRACK, MultiviewX and synth output.
pub mod annotation;
pub mod grid;
pub mod output_dir;
pub mod reprojection;
pub mod scene;
pub mod scene_check;
pub mod split;
pub mod targets;
pub mod wildtrack;
pub mod writer;

pub use crate::geometry::Area;
pub use annotation::{FrameAnnotation, PersonAnnotation};
pub use grid::Grid;
pub use scene::{SceneCamera, SceneConfig};
pub use split::Split;
pub use wildtrack::Dataset;
pub use writer::DatasetWriter;
