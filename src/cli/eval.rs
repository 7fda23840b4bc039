//! `mcmot eval`: the WILDTRACK protocol on a dataset split — BEV points at 1 m and 0.5 m, and
//! 2D boxes per camera at IoU 0.5 with their sum — as one table, or the same numbers as JSON.
//!
//! MOTP reads as the papers print it: (1 − d̄/threshold)·100 on the ground plane and
//! (1 − d̄)·100, the mean IoU, per camera. In `--json` it is the same value as a fraction, and
//! `motp_raw` is py-motmetrics' own (mean distance in metres, or mean 1 − IoU). `--by-views`
//! adds the BEV recall at 1 m per number of cameras that see the person.
use crate::cli::dataset_args::DatasetArgs;
use crate::eval::dataset_eval::{
    read_predictions, score_dataset, BevTruth, DatasetScores, CAMERA_MIN_IOU, MAIN_BEV_THRESHOLD,
};
use crate::eval::misses_by_views::{recall_by_views, ViewsRecall};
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
    /// Also split the BEV recall at 1 m by how many cameras see each person.
    #[arg(long)]
    pub by_views: bool,
}

pub fn run(args: EvalArgs) -> Result<()> {
    let dataset = args.dataset.open()?;
    let predictions = read_predictions(&args.pred, &dataset)?;
    // Fitting the people's targets is most of the work: once, for the scores and the split.
    let truth = BevTruth::new(&dataset, args.dataset.split);
    let scores = score_dataset(&truth, &predictions)?;
    let by_views = args
        .by_views
        .then(|| recall_by_views(&truth, &predictions.bev, MAIN_BEV_THRESHOLD))
        .transpose()?;
    if args.json {
        let mut report = report_json(&scores);
        if let Some(rows) = &by_views {
            report["bev_recall_by_views"] = by_views_json(rows);
        }
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", render_table(&table_rows(&scores)));
        println!(
            "BEV: py-motmetrics, Euclidean; MOTP = (1 - mean distance / threshold). \
             Cameras: IoU {CAMERA_MIN_IOU}; MOTP = mean IoU."
        );
        if let Some(rows) = &by_views {
            print!("{}", by_views_table(rows));
        }
    }
    Ok(())
}

fn by_views_table(rows: &[ViewsRecall]) -> String {
    let mut table = format!(
        "BEV {MAIN_BEV_THRESHOLD:.1} m recall by the cameras that see each person:\n\
         {:>8} {:>8} {:>8} {:>8}\n",
        "cameras", "GT", "missed", "Rcll"
    );
    for row in rows {
        table += &format!(
            "{:>8} {:>8} {:>8} {:>7.1}%\n",
            row.views,
            row.objects,
            row.missed,
            100.0 * row.recall()
        );
    }
    table
}

fn by_views_json(rows: &[ViewsRecall]) -> Value {
    rows.iter()
        .map(|row| {
            serde_json::json!({
                "cameras": row.views,
                "num_objects": row.objects,
                "fn": row.missed,
                "recall": row.recall(),
            })
        })
        .collect()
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
