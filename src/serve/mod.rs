//! The streaming tracking service (docs/design.md §11): sessions of calibrated cameras, one
//! timestep of frames per request, tracks kept between timesteps by one model worker thread.
pub mod api;
pub mod app;
pub mod auth;
pub mod body;
pub mod body_deadline;
pub mod client;
pub mod config;
pub mod decode;
pub mod error;
pub mod events_api;
pub mod frames_api;
pub mod listener;
pub mod metrics;
pub mod ops_api;
pub mod persist;
pub mod queue;
pub mod scenes;
pub mod server;
pub mod session;
pub mod session_request;
pub mod sessions_api;
pub mod snapshot_api;
pub mod viewer;
pub mod worker;
