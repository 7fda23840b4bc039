//! Synthetic scenes (docs/design.md §6): a crowd walking through a calibrated scene, rendered
//! with real occlusion into a dataset in the WILDTRACK format.
pub mod appearance;
pub mod background;
pub mod config;
pub mod domain;
pub mod generate;
pub mod person;
pub mod random_rig;
pub mod raster;
pub mod render;
pub mod scene_dataset;
pub mod walkers;

pub use appearance::{Appearance, Band, BodyShape, Fill, Pattern};
pub use background::{Backdrop, Background};
pub use config::SynthConfig;
pub use domain::{DomainRandomization, Light, Randomization};
pub use generate::{backdrop, generate, simulate, SynthFrame};
pub use person::Person;
pub use random_rig::{random_rig, RandomRig, RigSpec};
pub use render::{annotated_box, render_view, ViewRender, Visibility};
pub use scene_dataset::{rendered_cameras, write_dataset};
pub use walkers::Crowd;
