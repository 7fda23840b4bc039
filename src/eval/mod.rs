//! Tracking evaluation: CLEAR, identity and HOTA metrics in the semantics of py-motmetrics
//! 1.4.0 and TrackEval (docs/design.md §10), over generic per-frame ground truth and predictions,
//! with MOTChallenge and BEV track file I/O.
pub mod assignment;
pub mod bev_tracks;
pub mod clear_mod;
pub mod dataset_eval;
pub mod distance;
pub mod error;
pub mod evaluate;
pub mod frame_data;
pub mod matrix;
pub mod misses_by_views;
pub mod motchallenge;
pub mod motmetrics;
pub mod pairwise;
pub mod report;
pub mod scores;
pub mod trackeval;
pub mod trackeval_export;

pub use distance::{Distance, Euclidean, Iou, Point, XywhBox};
pub use error::EvalError;
pub use evaluate::evaluate;
pub use frame_data::{Detection, Frame, Sequence, TrackId};
pub use scores::{Metrics, Mode, Scores};
