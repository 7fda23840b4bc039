//! mcmot: a multi-camera multi-object tracker. People are cylinders on the ground plane of one
//! world frame in metres; every camera is a calibration onto that frame (docs/design.md §2).
// No function over 80 lines (clippy.toml); tests/source_limits.rs checks the exceptions.
#![deny(clippy::too_many_lines)]
pub mod appearance;
pub mod bench;
pub mod cli;
pub mod dataset;
pub mod eval;
pub mod geometry;
pub mod model;
pub mod perturb;
pub mod preprocess;
pub mod serve;
pub mod synth;
pub mod track;
pub mod train;
pub mod viz;
