//! `mcmot track`: offline tracking of a dataset split with a checkpoint; writes the files
//! `mcmot eval` scores (`tracks_bev.csv`, `mot/<camera>.txt`).
use crate::cli::compute_args::ComputeArgs;
use crate::cli::dataset_args::DatasetArgs;
use crate::cli::frame_seconds::FrameSecondsArgs;
use crate::eval::dataset_eval::write_predictions;
use crate::model::checkpoint;
use crate::preprocess::camera_indices;
use crate::track::offline::OfflineRun;
use crate::track::stored_config::read_tracker_config;
use crate::track::{TrackerConfig, TrackerKind};
use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct TrackArgs {
    /// Checkpoint (safetensors) to track with.
    #[arg(long)]
    pub model: PathBuf,
    #[command(flatten)]
    pub dataset: DatasetArgs,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Association: the model's track queries, SORT on its object queries, or SORT on its
    /// BEV heatmap's peaks. By default the one the checkpoint's thresholds were tuned for
    /// (what `mcmot serve` uses), else `queries`.
    #[arg(long, value_enum)]
    pub tracker: Option<TrackerKind>,
    /// Only these cameras (comma-separated ids), e.g. `--cameras C1` for single-view.
    #[arg(long, value_delimiter = ',')]
    pub cameras: Option<Vec<String>>,
    #[command(flatten)]
    pub thresholds: ThresholdArgs,
    #[command(flatten)]
    pub time: FrameSecondsArgs,
    #[command(flatten)]
    pub compute: ComputeArgs,
}

/// Overrides of the tracker's thresholds (docs/design.md §9 defaults, or the checkpoint's own).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ThresholdArgs {
    #[arg(long)]
    pub det_thresh: Option<f64>,
    #[arg(long)]
    pub track_thresh: Option<f64>,
    #[arg(long)]
    pub reid_thresh: Option<f64>,
}

impl ThresholdArgs {
    pub fn apply(&self, config: TrackerConfig) -> Result<TrackerConfig> {
        config.with_overrides(self.det_thresh, self.track_thresh, self.reid_thresh)
    }
}

pub fn run(args: TrackArgs) -> Result<()> {
    tch::set_num_threads(num_threads());
    let (device, kind) = args.compute.resolve()?;
    let dataset = args.dataset.open()?;
    let model = checkpoint::load_for_inference(&args.model, device, kind)
        .with_context(|| format!("cannot load model {}", args.model.display()))?;
    let config = args
        .thresholds
        .apply(read_tracker_config(&args.model, args.tracker)?)?;
    let run = OfflineRun {
        model: &model,
        dataset: &dataset,
        split: args.dataset.split,
        cameras: camera_indices(&dataset, args.cameras.as_deref())?,
        config,
        frame_seconds: args.time.frame_seconds,
        progress: true,
    };
    let rows = run.run()?;
    write_predictions(&args.out, &dataset, &rows)?;
    let ids: std::collections::BTreeSet<i64> = rows.iter().map(|r| r.id).collect();
    println!(
        "tracked {} frames: {} track rows, {} identities -> {}",
        dataset.split(args.dataset.split).len(),
        rows.len(),
        ids.len(),
        args.out.display()
    );
    println!(
        "score it: mcmot eval --data {} --pred {}",
        args.dataset.data.display(),
        args.out.display()
    );
    Ok(())
}

/// Torch's intra-op threads: all cores unless `MCMOT_THREADS` says otherwise.
pub fn num_threads() -> i32 {
    std::env::var("MCMOT_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get() as i32))
}
