//! The standard split: the first 90% of frames train, the last 10% test (docs/design.md §6).
use clap::ValueEnum;
use serde::{Deserialize, Serialize};

pub const TRAIN_FRACTION: f64 = 0.9;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    Train,
    Test,
    All,
}

impl Split {
    /// The index range of this split among `num_frames` frames in time order.
    pub fn range(self, num_frames: usize) -> std::ops::Range<usize> {
        let train_end = (num_frames as f64 * TRAIN_FRACTION).floor() as usize;
        match self {
            Split::Train => 0..train_end,
            Split::Test => train_end..num_frames,
            Split::All => 0..num_frames,
        }
    }
}
