//! The flags of every command that reads one split of a dataset: `--data`, `--scene`,
//! `--split`.
use crate::dataset::{Dataset, Split};
use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone)]
pub struct DatasetArgs {
    /// Dataset root in the WILDTRACK layout.
    #[arg(long)]
    pub data: PathBuf,
    /// Scene config; defaults to the dataset's own scene.toml.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Frames to use: `test` is the held-back last 10 %, `all` a whole held-out sequence.
    #[arg(long, value_enum, default_value = "test")]
    pub split: Split,
}

impl DatasetArgs {
    pub fn open(&self) -> Result<Dataset> {
        Dataset::open(&self.data, self.scene.as_deref())
    }
}
