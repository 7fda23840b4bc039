//! What every command does before the model sees a timestep: camera images to the model's
//! input tensor, and a dataset's cameras to the model's scene geometry. Training, offline
//! tracking, the service and the benchmarks share it.
pub mod images;
pub mod scaled_decode;
pub mod scene_view;

pub use images::{resize_for_model, to_model_bytes, to_model_input};
pub use scaled_decode::{decode_at_least, decode_for_model, fit, read_image_for_model};
pub use scene_view::{camera_indices, scene_geometry};
