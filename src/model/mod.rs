//! The MCMOT transformer (docs/design.md §7): a shared backbone over all cameras, then either the
//! thesis's `global` DETR or the `bev` lifting decoder, with per-query cylinder heads.
pub mod association_maps;
pub mod attention;
pub mod backbone;
pub mod bev;
pub mod bev_decoder;
pub mod bev_encoder;
pub mod checkpoint;
pub mod colour_lift;
pub mod config;
pub mod cylinder_codec;
pub mod dense_head;
pub mod device;
pub mod embedding_head;
pub mod folded_conv;
pub mod heads;
pub mod init;
pub mod mcmot;
pub mod memory_format;
pub mod mlp;
pub mod motion_head;
pub mod norm;
pub mod position;
pub mod precision;
pub mod queries;
pub mod scene;
pub mod transformer;

pub use checkpoint::{LoadReport, ShapeMismatch};
pub use config::{Architecture, ModelConfig, ViewPooling};
pub use cylinder_codec::CylinderCodec;
pub use dense_head::DenseMaps;
pub use device::DeviceSpec;
pub use heads::LayerOutput;
pub use mcmot::{Mcmot, ModelOutput, StepInput};
pub use precision::Precision;
pub use queries::TrackQueries;
pub use scene::{SceneCache, SceneGeometry};
