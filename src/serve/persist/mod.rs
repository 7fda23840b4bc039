//! Durable sessions (docs/design.md §11): a session's whole state as one versioned snapshot,
//! sealed (checksummed, or signed with `snapshot_key`), kept after every answered timestep in
//! `state_dir` (one node) or in `state_store` (shared by replicas), read back on start
//! (`saved_sessions`) or when a replica is asked about a session it does not hold
//! (`store_sync`), and moved between servers by `GET .../snapshot` and
//! `POST /v1/sessions/restore`.
pub mod cameras;
pub mod seal;
pub mod session_store;
pub mod snapshot;
pub mod state_dir;
