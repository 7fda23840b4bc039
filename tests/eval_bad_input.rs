//! Bad input to `mcmot metrics` and the readers: each case is a clear error naming the file,
//! line and field, or a correct result (an empty prediction file scores, it does not crash).
use mcmot::eval::bev_tracks::read_bev_tracks;
use mcmot::eval::motchallenge::{box_sequence, read_motchallenge};
use mcmot::eval::{evaluate, Iou, Mode};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const GT: &str =
    "1,1,10,10,20,40,1,-1,-1,-1\n1,2,50,10,20,40,1,-1,-1,-1\n2,1,12,10,20,40,1,-1,-1,-1\n";

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn metrics(gt: &Path, pred: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .arg("metrics")
        .arg("--gt")
        .arg(gt)
        .arg("--pred")
        .arg(pred)
        .args(extra)
        .output()
        .unwrap()
}

fn error_of(output: &Output) -> String {
    assert!(!output.status.success(), "expected a failure");
    String::from_utf8_lossy(&output.stderr).into_owned()
}

#[test]
fn a_short_row_names_its_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let gt = write(dir.path(), "gt.txt", GT);
    let pred = write(dir.path(), "pred.txt", "1,1,10,10,20,40,1\n1,2,50\n");
    let message = error_of(&metrics(&gt, &pred, &["--iou", "0.5"]));
    assert!(
        message.contains("pred.txt:2: field `row`: expected 7 to 10 fields"),
        "{message}"
    );
}

#[test]
fn a_non_numeric_field_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "gt.txt", "1,1,10,ten,20,40,1\n");
    let message = read_motchallenge(&path).unwrap_err().to_string();
    assert!(
        message.ends_with("gt.txt:1: field `y`: `ten` is not a number"),
        "{message}"
    );
    let path = write(dir.path(), "f.txt", "1.5,1,10,10,20,40,1\n");
    let message = read_motchallenge(&path).unwrap_err().to_string();
    assert!(
        message.contains("f.txt:1: field `frame`: `1.5` is not an integer"),
        "{message}"
    );
    let path = write(dir.path(), "n.txt", "1,1,10,nan,20,40,1\n");
    assert!(read_motchallenge(&path)
        .unwrap_err()
        .to_string()
        .contains("not finite"));
}

#[test]
fn a_duplicate_id_in_a_frame_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let gt = write(dir.path(), "gt.txt", GT);
    let pred = write(
        dir.path(),
        "pred.txt",
        "2,7,10,10,20,40,1\n2,7,50,10,20,40,1\n",
    );
    let message = error_of(&metrics(&gt, &pred, &["--iou", "0.5"]));
    assert!(
        message.contains("frame 2: prediction id 7 occurs twice"),
        "{message}"
    );
}

#[test]
fn an_empty_prediction_file_scores_in_both_modes() {
    let dir = tempfile::tempdir().unwrap();
    let gt = write(dir.path(), "gt.txt", GT);
    let pred = write(dir.path(), "pred.txt", "");
    for mode in ["motmetrics", "trackeval"] {
        let output = metrics(&gt, &pred, &["--iou", "0.5", "--json", "--mode", mode]);
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let json: Value = serde_json::from_slice(&output.stdout).unwrap();
        assert_eq!(json["fn"], 3, "{mode}");
        assert_eq!(json["fp"], 0);
        assert_eq!(json["num_predictions"], 0);
        assert_eq!(json["num_frames"], 2);
        assert_eq!(json["mota"], 0.0);
        assert_eq!(json["recall"], 0.0);
        assert_eq!(json["idf1"], 0.0);
        assert_eq!(json["hota"], 0.0);
        assert_eq!(json["ml"], 2);
        // py-motmetrics divides 0 by 0 there; TrackEval divides by max(1, ·).
        let undefined = if mode == "motmetrics" {
            Value::Null
        } else {
            Value::from(0.0)
        };
        assert_eq!(json["precision"], undefined);
        assert_eq!(json["motp"], undefined);
    }
    let rows = read_motchallenge(&pred).unwrap();
    let scores = evaluate(
        &box_sequence(&read_motchallenge(&gt).unwrap(), &rows),
        &Iou { min_iou: 0.5 },
        Mode::Motmetrics,
    );
    assert_eq!(scores.unwrap().metrics().fn_, 3);
}

#[test]
fn bev_files_need_their_header_and_finite_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "t.csv", "frame,id,x,y\n0,1,2,3\n");
    let message = read_bev_tracks(&path).unwrap_err().to_string();
    assert!(
        message.contains("t.csv:1: field `header`: expected `frame,id,x,y,height,radius,score`"),
        "{message}"
    );
    let path = write(
        dir.path(),
        "u.csv",
        "frame,id,x,y,height,radius,score\n0,1,2,inf,1.7,0.3,1\n",
    );
    let message = read_bev_tracks(&path).unwrap_err().to_string();
    assert!(
        message.contains("u.csv:2: field `y`: `inf` is not a finite number"),
        "{message}"
    );
    let path = write(dir.path(), "v.csv", "frame,id,x,y,height,radius,score\n");
    assert!(read_bev_tracks(&path).unwrap().is_empty());
}

#[test]
fn bev_files_score_by_distance_and_reject_iou() {
    let dir = tempfile::tempdir().unwrap();
    let header = "frame,id,x,y,height,radius,score\n";
    let gt = write(
        dir.path(),
        "gt.csv",
        &format!("{header}0,1,0,0,1.7,0.3,1\n0,2,5,5,1.7,0.3,1\n"),
    );
    let pred = write(
        dir.path(),
        "pred.csv",
        &format!("{header}0,9,0.6,0,1.7,0.3,0.9\n"),
    );
    let output = metrics(&gt, &pred, &["--dist", "1.0", "--json"]);
    let json: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(
        (json["fn"].as_u64(), json["fp"].as_u64()),
        (Some(1), Some(0))
    );
    assert!((json["motp"].as_f64().unwrap() - 0.6).abs() < 1e-12);
    let output = metrics(&gt, &pred, &["--dist", "0.5", "--json"]);
    let json: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(
        (json["fn"].as_u64(), json["fp"].as_u64()),
        (Some(2), Some(1))
    );
    let message = error_of(&metrics(&gt, &pred, &["--iou", "0.5"]));
    assert!(message.contains("--iou needs boxes"), "{message}");
}

#[test]
fn unpaired_files_and_missing_thresholds_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let gt = write(dir.path(), "gt.txt", GT);
    let message = error_of(&metrics(&gt, &gt, &[]));
    assert!(
        message.contains("--iou") && message.contains("--dist"),
        "{message}"
    );
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(["metrics", "--iou", "0.5", "--gt"])
        .arg(&gt)
        .arg("--gt")
        .arg(&gt)
        .arg("--pred")
        .arg(&gt)
        .output()
        .unwrap();
    assert!(error_of(&output).contains("got 2 --gt files but 1 --pred files"));
    let message = error_of(&metrics(&gt, &gt, &["--iou", "1.5"]));
    assert!(message.contains("--iou must be in (0, 1]"), "{message}");
}
