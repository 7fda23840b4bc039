//! Online tracking in BEV (DESIGN.md §9): the track-query state machine shared verbatim by
//! offline tracking and the service, and a SORT-style baseline on the same detections.
pub mod kalman;
pub mod sort;
pub mod tracker;

pub use sort::{SortConfig, SortTracker};
pub use tracker::{QueryOutput, Track, TrackQuery, TrackStatus, Tracker, TrackerConfig};
