//! `mcmot eval`: the WILDTRACK protocol on a dataset split — BEV points at 1 m and 0.5 m, and
//! 2D boxes per camera at IoU 0.5 with their sum — as one table, or the same numbers as JSON.
//!
//! MOTP reads as the papers print it: (1 − d̄/threshold)·100 on the ground plane and
//! (1 − d̄)·100, the mean IoU, per camera. In `--json` it is the same value as a fraction, and
//! `motp_raw` is the tool's own (py-motmetrics: mean distance in metres, or mean 1 − IoU;
//! TrackEval: mean similarity). `--mode trackeval` scores in TrackEval's semantics instead of
//! py-motmetrics'. `--by-views` adds the BEV recall at 1 m per number of cameras that see the
//! person.
//!
//! Beside the tracking metrics, the BEV tracks are scored as detections the way MVDet, MVDeTr
//! and EarlyBird score WILDTRACK (`crate::eval::clear_mod`): MODA, MODP, precision and recall
//! at each BEV threshold (the papers use 0.5 m), under `bev_detection` in `--json`.
use crate::cli::dataset_args::DatasetArgs;
use crate::eval::clear_mod::ModCounts;
use crate::eval::dataset_eval::{
    read_predictions, score_dataset, BevTruth, DatasetScores, CAMERA_MIN_IOU, MAIN_BEV_THRESHOLD,
};
use crate::eval::misses_by_views::{recall_by_views, ViewsRecall};
use crate::eval::report::{metrics_json, percent, render_table, MotpColumn};
use crate::eval::{Metrics, Mode};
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
    /// Whose matching and counting semantics the tracking metrics reproduce.
    #[arg(long, value_enum, default_value = "motmetrics")]
    pub mode: Mode,
}

pub fn run(args: EvalArgs) -> Result<()> {
    let dataset = args.dataset.open()?;
    let predictions = read_predictions(&args.pred, &dataset)?;
    // Fitting the people's targets is most of the work: once, for the scores and the split.
    let truth = BevTruth::new(&dataset, args.dataset.split);
    let scores = score_dataset(&truth, &predictions, args.mode)?;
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
        let tool = match scores.mode() {
            Mode::Motmetrics => "py-motmetrics",
            Mode::Trackeval => "TrackEval",
        };
        println!(
            "BEV: {tool}, Euclidean; MOTP = (1 - mean distance / threshold). \
             Cameras: IoU {CAMERA_MIN_IOU}; MOTP = mean IoU."
        );
        print!("{}", detection_table(&scores.bev_detection));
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

/// What a row's matches compare, for its MOTP as the papers print it.
#[derive(Clone, Copy)]
enum Matched {
    /// Ground-plane points within this many metres.
    Points(f64),
    Boxes,
}

/// MOTP as the papers print it, a fraction: 1 − d̄/threshold on the ground plane, the mean IoU
/// per camera. py-motmetrics' raw MOTP is the mean distance (metres, or 1 − IoU); TrackEval's
/// is the mean similarity (IoU, or 1 − d/(2·threshold) for points, unclipped at a match).
fn paper_motp(raw: f64, mode: Mode, matched: Matched) -> f64 {
    match (mode, matched) {
        (Mode::Motmetrics, Matched::Points(threshold)) => 1.0 - raw / threshold,
        (Mode::Motmetrics, Matched::Boxes) => 1.0 - raw,
        (Mode::Trackeval, Matched::Points(_)) => 2.0 * raw - 1.0,
        (Mode::Trackeval, Matched::Boxes) => raw,
    }
}

/// Every row of the report: label, metrics, what its matches compare.
fn labelled_rows(scores: &DatasetScores) -> Vec<(String, Metrics, Matched)> {
    let mut rows: Vec<_> = scores
        .bev
        .iter()
        .map(|(t, s)| (format!("{t:.1}"), s.metrics(), Matched::Points(*t)))
        .collect();
    rows.extend(
        scores
            .cameras
            .iter()
            .map(|(name, s)| (name.clone(), s.metrics(), Matched::Boxes)),
    );
    rows.push((
        "combined".to_owned(),
        scores.cameras_combined.metrics(),
        Matched::Boxes,
    ));
    rows
}

fn table_rows(scores: &DatasetScores) -> Vec<(String, Metrics, MotpColumn)> {
    labelled_rows(scores)
        .into_iter()
        .map(|(label, mut metrics, matched)| {
            metrics.motp = paper_motp(metrics.motp, scores.mode(), matched);
            let label = match matched {
                Matched::Points(_) => format!("BEV {label} m"),
                Matched::Boxes if label == "combined" => "cameras".to_owned(),
                Matched::Boxes => label,
            };
            (label, metrics, MotpColumn::Percent)
        })
        .collect()
}

fn detection_table(rows: &[(f64, ModCounts)]) -> String {
    let mut table = format!(
        "BEV detection, MVDet's CLEAR MOD (per frame, Hungarian, match below the threshold; the \
         papers use 0.5 m):\n{:<9} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7}\n",
        "", "GT", "TP", "FP", "FN", "MODA", "MODP", "Prcn", "Rcll"
    );
    for (threshold, counts) in rows {
        table += &format!(
            "{:<9} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7}\n",
            format!("BEV {threshold:.1} m"),
            counts.num_objects,
            counts.true_positives,
            counts.false_positives,
            counts.misses,
            percent(counts.moda()),
            percent(counts.modp()),
            percent(counts.precision()),
            percent(counts.recall()),
        );
    }
    table
}

/// A ratio as JSON: `null` where it is undefined (0/0), as in the tracking rows.
fn ratio(value: f64) -> Value {
    serde_json::Number::from_f64(value).map_or(Value::Null, Value::Number)
}

fn detection_json(counts: &ModCounts) -> Value {
    serde_json::json!({
        "moda": ratio(counts.moda()),
        "modp": ratio(counts.modp()),
        "precision": ratio(counts.precision()),
        "recall": ratio(counts.recall()),
        "num_objects": counts.num_objects,
        "tp": counts.true_positives,
        "fp": counts.false_positives,
        "fn": counts.misses,
    })
}

fn report_json(scores: &DatasetScores) -> Value {
    let (mut bev, mut cameras) = (Map::new(), Map::new());
    for (label, metrics, matched) in labelled_rows(scores) {
        let mut json = metrics_json(&metrics);
        json.insert("motp_raw".into(), json["motp"].clone());
        json.insert(
            "motp".into(),
            ratio(paper_motp(metrics.motp, scores.mode(), matched)),
        );
        match matched {
            Matched::Points(_) => bev.insert(label, Value::Object(json)),
            Matched::Boxes => cameras.insert(label, Value::Object(json)),
        };
    }
    let bev_detection: Map<String, Value> = scores
        .bev_detection
        .iter()
        .map(|(t, counts)| (format!("{t:.1}"), detection_json(counts)))
        .collect();
    serde_json::json!({
        "mode": scores.mode(),
        "bev": bev,
        "bev_detection": bev_detection,
        "cameras": cameras,
    })
}
