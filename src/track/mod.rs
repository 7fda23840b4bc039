//! Online tracking in BEV (docs/design.md §9): the track-query state machine shared verbatim by
//! offline tracking and the service, and a SORT-style baseline on the same detections.
pub mod config;
pub mod detection;
pub mod elapsed;
pub mod embedding;
pub mod ground_map;
pub mod kalman;
pub mod learned_config;
pub mod motion_state;
pub mod offline;
pub mod online;
pub mod records;
pub mod sort;
mod sort_config;
pub mod stored_config;
pub mod threshold_search;
pub mod tracker;
pub mod tune;

pub use config::{
    LookConfig, QueriesConfig, SortConfig, SortHeatmapConfig, TrackerConfig, TrackerKind,
};
pub use detection::Detection;
pub use elapsed::Elapsed;
pub use embedding::Embedding;
pub use ground_map::{GroundMap, GroundMaps};
pub use learned_config::LearnedConfig;
pub use online::OnlineTracker;
pub use sort::SortTracker;
pub use tracker::{QueryOutput, Track, TrackQuery, TrackStatus, Tracker};
