//! The HTTP handlers, one file per resource. Each takes only the state it needs (axum
//! `FromRef` substates of `app::AppState`), never the whole.
pub mod events;
pub mod frames;
pub mod frames_form;
pub mod ops;
pub mod sessions;
pub mod snapshot;
