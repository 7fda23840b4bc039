//! The streaming tracking service (docs/design.md §11): sessions of calibrated cameras, one
//! timestep of frames per request, tracks kept between timesteps by one model worker thread.
//!
//! Layers, each importing only from those below it:
//! - server, listener: start-up, shutdown, connections;
//! - app, middleware, body_deadline: the router, its state and its middleware;
//! - handlers, viewer: one file per resource, each taking only the substate it needs;
//! - dispatch, decode_pool, body, session_geometry, saved_sessions, store_sync: what
//!   handlers, middleware and start-up ask of the layers below;
//! - worker: the model thread, which knows no HTTP;
//! - session_registry, session_key, event_streams, queue, persist, decode, scenes, limits,
//!   config, auth: sessions' public records and keys, open event streams, the job queue,
//!   snapshots and the session store, images, settings, tokens;
//! - wire, error, metrics: the wire types, the error answer, the metrics.
//!
//! `replay_client` is the other end: the client `mcmot replay` and `mcmot bench` use.
//!
//! No code here may panic where a request can reach it: `unwrap` and `expect` are denied
//! (start-up code that cannot fail says why where it allows one).
#![deny(clippy::unwrap_used, clippy::expect_used)]
pub mod app;
pub mod auth;
pub mod body;
pub mod body_deadline;
pub mod config;
pub mod decode;
pub mod decode_pool;
pub mod dispatch;
pub mod error;
pub mod event_streams;
pub mod handlers;
pub mod limits;
pub mod listener;
pub mod metrics;
pub mod middleware;
pub mod persist;
pub mod queue;
pub mod replay_client;
pub mod saved_sessions;
pub mod scenes;
pub mod server;
pub mod session_geometry;
pub mod session_key;
pub mod session_registry;
pub mod store_sync;
pub mod viewer;
pub mod wire;
pub mod worker;
