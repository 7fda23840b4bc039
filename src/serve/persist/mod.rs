//! Durable sessions (docs/design.md §11): a session's whole state as one versioned snapshot,
//! sealed (checksummed, or signed with `snapshot_key`), kept in `state_dir` after every
//! answered timestep, read back on start (`saved_sessions`), and moved between servers by
//! `GET .../snapshot` and `POST /v1/sessions/restore`.
pub mod cameras;
pub mod seal;
pub mod snapshot;
pub mod state_dir;
