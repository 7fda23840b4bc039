//! `mcmot eval`: the WILDTRACK protocol on a dataset split — BEV points at 1 m and 0.5 m, and
//! 2D boxes per camera at IoU 0.5 with their sum — as one table, or the same numbers as JSON.
//!
//! MOTP reads as the papers print it: (1 − d̄/threshold)·100 on the ground plane and
//! (1 − d̄)·100, the mean IoU, per camera. In `--json` it is the same value as a fraction, and
//! `motp_raw` is py-motmetrics' own (mean distance in metres, or mean 1 − IoU).
use crate::cli::dataset_args::DatasetArgs;
use crate::eval::dataset_eval::{read_predictions, score_dataset, DatasetScores, CAMERA_MIN_IOU};
use crate::eval::report::{metrics_json, render_table, MotpColumn};
use crate::eval::Metrics;
use anyhow::Result;
use serde_json::{Map, Value};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    #[command(flatten)]
    pub dataset: DatasetArgs,
    /// Prediction directory: tracks_bev.csv and optionally mot/<camera>.txt.
    #[arg(long)]
    pub pred: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: EvalArgs) -> Result<()> {
    let dataset = args.dataset.open()?;
    let predictions = read_predictions(&args.pred, &dataset)?;
    let scores = score_dataset(&dataset, args.dataset.split, &predictions)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report_json(&scores))?);
    } else {
        print!("{}", render_table(&table_rows(&scores)));
        println!(
            "BEV: py-motmetrics, Euclidean; MOTP = (1 - mean distance / threshold). \
             Cameras: IoU {CAMERA_MIN_IOU}; MOTP = mean IoU."
        );
    }
    Ok(())
}

fn table_rows(scores: &DatasetScores) -> Vec<(String, Metrics, MotpColumn)> {
    let mut rows: Vec<_> = scores
        .bev
        .iter()
        .map(|(t, s)| {
            (
                format!("BEV {t:.1} m"),
                s.metrics(),
                MotpColumn::PercentOfThreshold(*t),
            )
        })
        .collect();
    rows.extend(scores.cameras.iter().map(|(name, s)| {
        (
            name.clone(),
            s.metrics(),
            MotpColumn::PercentOfThreshold(1.0),
        )
    }));
    rows.push((
        "cameras".to_owned(),
        scores.cameras_combined.metrics(),
        MotpColumn::PercentOfThreshold(1.0),
    ));
    rows
}

fn report_json(scores: &DatasetScores) -> Value {
    let row = |metrics: Metrics, threshold: f64| {
        let mut json = metrics_json(&metrics);
        let paper_motp = 1.0 - metrics.motp / threshold;
        json.insert("motp_raw".into(), json["motp"].clone());
        json.insert(
            "motp".into(),
            serde_json::Number::from_f64(paper_motp).map_or(Value::Null, Value::Number),
        );
        Value::Object(json)
    };
    let bev: Map<String, Value> = scores
        .bev
        .iter()
        .map(|(t, s)| (format!("{t:.1}"), row(s.metrics(), *t)))
        .collect();
    let mut cameras: Map<String, Value> = scores
        .cameras
        .iter()
        .map(|(name, s)| (name.clone(), row(s.metrics(), 1.0)))
        .collect();
    cameras.insert(
        "combined".into(),
        row(scores.cameras_combined.metrics(), 1.0),
    );
    serde_json::json!({ "bev": bev, "cameras": cameras })
}
