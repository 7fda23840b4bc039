//! `mcmot metrics`: scores prediction files against ground-truth files, one pair per sequence
//! plus their combination, in py-motmetrics' or TrackEval's semantics.
//!
//! Files ending in `.csv` are BEV track files (`frame,id,x,y,height,radius,score`); any other
//! file is MOTChallenge text. `--iou` compares boxes; `--dist` compares ground-plane points
//! (a BEV file's x, y or a MOTChallenge file's world x, y). On points, TrackEval's CLEAR,
//! Identity and HOTA use its Euclidean similarity `max(0, 1 − d / (2·dist))` with a match at
//! similarity 0.5, i.e. at `d ≤ dist`.
use crate::eval::bev_tracks::{bev_sequence, read_bev_tracks};
use crate::eval::motchallenge::{box_sequence, read_motchallenge, world_sequence};
use crate::eval::report::{metrics_json, render_table, MotpColumn};
use crate::eval::{evaluate, Euclidean, Iou, Mode, Scores};
use anyhow::{bail, Context, Result};
use serde_json::Value;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("distance").required(true).args(["iou", "dist"])))]
pub struct MetricsArgs {
    /// Ground-truth file; repeat for several sequences, paired in order with --pred.
    #[arg(long, required = true)]
    pub gt: Vec<PathBuf>,
    /// Prediction file; repeat for several sequences.
    #[arg(long, required = true)]
    pub pred: Vec<PathBuf>,
    /// Match boxes with at least this IoU (e.g. 0.5).
    #[arg(long)]
    pub iou: Option<f64>,
    /// Match ground-plane points at most this far apart, in metres (e.g. 1.0).
    #[arg(long)]
    pub dist: Option<f64>,
    /// Whose matching and counting semantics to reproduce.
    #[arg(long, value_enum, default_value = "motmetrics")]
    pub mode: Mode,
    /// Print JSON (the combined metrics at the top level, each sequence under `sequences`).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: MetricsArgs) -> Result<()> {
    if args.gt.len() != args.pred.len() {
        bail!(
            "got {} --gt files but {} --pred files; give one --pred per --gt",
            args.gt.len(),
            args.pred.len()
        );
    }
    let mut per_sequence = Vec::new();
    for (gt, pred) in args.gt.iter().zip(&args.pred) {
        let scores = score_pair(gt, pred, &args)
            .with_context(|| format!("scoring {} against {}", pred.display(), gt.display()))?;
        per_sequence.push(scores);
    }
    let overall = Scores::combine(&per_sequence).metrics();
    if args.json {
        let mut out = metrics_json(&overall);
        out.insert("mode".into(), serde_json::to_value(args.mode)?);
        if per_sequence.len() > 1 {
            let sequences =
                args.gt
                    .iter()
                    .zip(&args.pred)
                    .zip(&per_sequence)
                    .map(|((gt, pred), s)| {
                        let mut row = metrics_json(&s.metrics());
                        row.insert("gt".into(), Value::from(gt.display().to_string()));
                        row.insert("pred".into(), Value::from(pred.display().to_string()));
                        Value::Object(row)
                    });
            out.insert("sequences".into(), Value::Array(sequences.collect()));
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        let mut rows: Vec<_> = args
            .gt
            .iter()
            .zip(&per_sequence)
            .map(|(gt, s)| (sequence_label(gt), s.metrics(), MotpColumn::Raw))
            .collect();
        if per_sequence.len() > 1 {
            rows.push(("OVERALL".to_owned(), overall, MotpColumn::Raw));
        }
        print!("{}", render_table(&rows));
    }
    Ok(())
}

fn score_pair(gt: &Path, pred: &Path, args: &MetricsArgs) -> Result<Scores> {
    let is_bev = |p: &Path| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    if is_bev(gt) != is_bev(pred) {
        bail!("one file is a BEV .csv and the other MOTChallenge text; give two of one kind");
    }
    if let Some(min_iou) = args.iou {
        if !(min_iou > 0.0 && min_iou <= 1.0) {
            bail!("--iou must be in (0, 1], got {min_iou}");
        }
        if is_bev(gt) {
            bail!("--iou needs boxes, but BEV .csv files hold ground points; use --dist");
        }
        let sequence = box_sequence(&read_motchallenge(gt)?, &read_motchallenge(pred)?);
        return Ok(evaluate(&sequence, &Iou { min_iou }, args.mode)?);
    }
    let threshold = args.dist.expect("clap requires --iou or --dist");
    if !(threshold.is_finite() && threshold > 0.0) {
        bail!("--dist must be a positive number of metres, got {threshold}");
    }
    let sequence = if is_bev(gt) {
        bev_sequence(&read_bev_tracks(gt)?, &read_bev_tracks(pred)?)
    } else {
        world_sequence(&read_motchallenge(gt)?, &read_motchallenge(pred)?)
    };
    Ok(evaluate(&sequence, &Euclidean { threshold }, args.mode)?)
}

/// `TUD-Campus/gt.txt` reads better as `TUD-Campus` when the file has a generic name.
fn sequence_label(gt: &Path) -> String {
    let stem = gt
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    match gt.parent().and_then(Path::file_name) {
        Some(dir) if stem == "gt" => dir.to_string_lossy().into_owned(),
        _ => stem,
    }
}
