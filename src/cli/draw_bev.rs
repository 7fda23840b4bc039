//! `mcmot draw-bev`: a bird's-eye-view PNG of a whole split, the ground truth's paths above a
//! tracker's, so identity switches and fragments show at a glance.
use crate::cli::dataset_args::DatasetArgs;
use crate::eval::bev_tracks::read_bev_tracks;
use crate::eval::dataset_eval::BEV_TRACKS_FILE;
use crate::viz::bev_plot::{plot_bev, Trajectory};
use anyhow::{Context, Result};
use std::collections::{BTreeMap, HashSet};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct DrawBevArgs {
    #[command(flatten)]
    pub dataset: DatasetArgs,
    /// Prediction directory with the `tracks_bev.csv` that `mcmot track` / `mcmot replay` write.
    #[arg(long)]
    pub pred: PathBuf,
    /// PNG file to write.
    #[arg(long)]
    pub out: PathBuf,
}

/// Groups (id, x, y) points, already in frame order, into one trajectory per id.
fn trajectories(points: impl Iterator<Item = (i64, f64, f64)>) -> Vec<Trajectory> {
    let mut by_id: BTreeMap<i64, Vec<(f64, f64)>> = BTreeMap::new();
    for (id, x, y) in points {
        by_id.entry(id).or_default().push((x, y));
    }
    by_id
        .into_iter()
        .map(|(id, points)| Trajectory { id, points })
        .collect()
}

pub fn run(args: DrawBevArgs) -> Result<()> {
    let dataset = args.dataset.open()?;
    let frames = dataset.split(args.dataset.split);
    let in_split: HashSet<i64> = frames.iter().map(|f| i64::from(f.frame)).collect();
    let truth = trajectories(frames.iter().flat_map(|frame| {
        dataset
            .targets(frame)
            .into_iter()
            .map(|(id, c)| (id, c.x, c.y))
    }));
    let path = args.pred.join(BEV_TRACKS_FILE);
    let mut rows =
        read_bev_tracks(&path).with_context(|| format!("field `--pred`: {}", path.display()))?;
    rows.retain(|row| in_split.contains(&row.frame));
    rows.sort_by_key(|row| row.frame);
    let tracks = trajectories(rows.iter().map(|r| (r.id, r.cylinder.x, r.cylinder.y)));
    let caption = |what: &str, count: usize| {
        format!(
            "{what}: {count} ids over {} frames ({:?} split)",
            frames.len(),
            args.dataset.split
        )
    };
    let panels = [
        (caption("ground truth", truth.len()), truth),
        (caption("tracks", tracks.len()), tracks),
    ];
    plot_bev(&dataset.scene.area, &panels, &args.out)?;
    tracing::info!(out = %args.out.display(), "bird's-eye view written");
    Ok(())
}
