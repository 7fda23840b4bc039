//! `mcmot replay`: streams a dataset through a running `mcmot serve`, in a session opened with
//! the dataset's own calibration, and writes the answered tracks in the files `mcmot track`
//! writes, so `mcmot eval` scores the service end to end.
use crate::cli::dataset_args::DatasetArgs;
use crate::cli::frame_seconds::FrameSecondsArgs;
use crate::eval::dataset_eval::write_predictions;
use crate::serve::replay_client::{read_timestep, ApiClient};
use crate::serve::wire::CreateSession;
use crate::track::records::bev_rows;
use anyhow::{bail, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// Base URL of the service, e.g. http://127.0.0.1:8080.
    #[arg(long)]
    pub server: String,
    /// Bearer token, for a server with `auth_tokens` (read from MCMOT_TOKEN when not given, so
    /// that it stays out of the process list).
    #[arg(long, env = "MCMOT_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
    #[command(flatten)]
    pub dataset: DatasetArgs,
    /// Output directory.
    #[arg(long, default_value = "out/replay")]
    pub out: PathBuf,
    /// Each timestep's `timestamp` (posted when given).
    #[command(flatten)]
    pub time: FrameSecondsArgs,
}

pub fn run(args: ReplayArgs) -> Result<()> {
    let dataset = args.dataset.open()?;
    let frames = dataset.split(args.dataset.split);
    if frames.is_empty() {
        bail!(
            "dataset {}: the {:?} split has no frames",
            dataset.root.display(),
            args.dataset.split
        );
    }
    let client = ApiClient::new(&args.server, args.token.as_deref())?;
    let session = client.open_session(&CreateSession::inline(&dataset))?;
    let bar = ProgressBar::new(frames.len() as u64).with_style(
        ProgressStyle::with_template("replay {bar:40} {pos}/{len} frames {per_sec} eta {eta}")
            .expect("a valid template"),
    );
    let mut rows = Vec::new();
    for frame in frames {
        let images = read_timestep(&dataset, frame.frame)?;
        let timestamp = args.time.frame_seconds.map(|s| f64::from(frame.frame) * s);
        let answer = client.post_timestep(&session.session_id, frame.frame, timestamp, &images)?;
        let tracks: Vec<_> = answer.tracks.iter().map(|t| t.to_track()).collect();
        rows.extend(bev_rows(frame.frame, &tracks));
        bar.inc(1);
    }
    bar.finish_and_clear();
    client.close_session(&session.session_id)?;
    write_predictions(&args.out, &dataset, &rows)?;
    println!(
        "replayed {} frames through {}: {} track rows -> {}",
        frames.len(),
        client.base(),
        rows.len(),
        args.out.display()
    );
    Ok(())
}
