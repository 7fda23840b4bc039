//! The streaming tracking service (docs/design.md §11): sessions of calibrated cameras, one
//! timestep of frames per request, tracks kept between timesteps by one model worker thread.
pub mod api;
pub mod app;
pub mod body;
pub mod client;
pub mod config;
pub mod decode;
pub mod error;
pub mod frames_api;
pub mod metrics;
pub mod ops_api;
pub mod queue;
pub mod scenes;
pub mod server;
pub mod session;
pub mod session_request;
pub mod sessions_api;
pub mod worker;
