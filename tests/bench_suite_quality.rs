//! `mcmot bench --suite/--student-suite`: the suite's mean IDF1 and the student's drop against
//! hand-computed numbers, and suites of different renders refused by field.
use mcmot::bench::suite_quality::compare;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A suite.json as scripts/eval_suite.sh writes it: (key, synth seed, IDF1 at 1 m) rows, plus
/// one row that was not run.
fn write_suite(dir: &Path, name: &str, rows: &[(&str, u64, f64)]) -> PathBuf {
    let mut scenarios: Vec<_> = rows
        .iter()
        .map(|(key, seed, idf1)| {
            json!({
                "scenario": key, "key": key, "synth_seed": seed, "people": 20, "frames": 100,
                "perturb_seed": seed + 1, "status": "ok",
                "bev": {"1.0": {"idf1": idf1, "mota": 0.9}, "0.5": {"idf1": 0.5, "mota": 0.4}}
            })
        })
        .collect();
    scenarios.push(json!({"scenario": "skipped", "key": "skipped", "status": "not run"}));
    let path = dir.join(name);
    let suite = json!({"model": name, "frames": 100, "scenarios": scenarios});
    std::fs::write(&path, serde_json::to_string(&suite).unwrap()).unwrap();
    path
}

#[test]
fn means_drop_and_worst_row_match_a_hand_computation() {
    let dir = tempfile::tempdir().unwrap();
    let teacher = write_suite(
        dir.path(),
        "teacher.json",
        &[
            ("clean", 10, 0.95),
            ("cast30", 20, 0.93),
            ("jpeg75", 30, 0.91),
        ],
    );
    let student = write_suite(
        dir.path(),
        "student.json",
        &[
            ("jpeg75", 30, 0.88),
            ("clean", 10, 0.96),
            ("cast30", 20, 0.92),
        ],
    );
    let sets = compare(std::slice::from_ref(&teacher), &[student]).unwrap();
    assert_eq!(sets.len(), 1);
    let set = &sets[0];
    assert_eq!(set.teacher.rows, 3, "the row not run is left out");
    assert!((set.teacher.mean_idf1 - 0.93).abs() < 1e-12);
    let student = set.student.as_ref().unwrap();
    assert!((student.mean_idf1 - (0.88 + 0.96 + 0.92) / 3.0).abs() < 1e-12);
    // (0.95 + 0.93 + 0.91 - 0.88 - 0.96 - 0.92) / 3 = 0.01.
    assert!((set.mean_drop_points.unwrap() - 1.0).abs() < 1e-9);
    let worst = set.worst_row.as_ref().unwrap();
    assert_eq!(worst.key, "jpeg75");
    assert!((worst.points - 3.0).abs() < 1e-9);

    let alone = compare(&[teacher], &[]).unwrap();
    assert!(alone[0].student.is_none() && alone[0].worst_row.is_none());
}

#[test]
fn suites_of_other_renders_or_rows_are_refused_by_field() {
    let dir = tempfile::tempdir().unwrap();
    let teacher = write_suite(
        dir.path(),
        "t.json",
        &[("clean", 10, 0.95), ("gamma", 20, 0.9)],
    );
    let other_seed = write_suite(
        dir.path(),
        "s1.json",
        &[("clean", 1010, 0.95), ("gamma", 20, 0.9)],
    );
    let missing = write_suite(dir.path(), "s2.json", &[("clean", 10, 0.95)]);
    let extra = write_suite(
        dir.path(),
        "s3.json",
        &[("clean", 10, 0.95), ("gamma", 20, 0.9), ("blur1", 30, 0.9)],
    );
    for (student, says) in [
        (&other_seed, "rendered seed 1010"),
        (&missing, "no scored row `gamma`"),
        (&extra, "row `blur1` that"),
    ] {
        let error = compare(
            std::slice::from_ref(&teacher),
            std::slice::from_ref(student),
        )
        .unwrap_err()
        .to_string();
        assert!(
            error.contains("`--student-suite`") && error.contains(says),
            "{error}"
        );
    }
    let error = compare(
        std::slice::from_ref(&teacher),
        &[teacher.clone(), teacher.clone()],
    )
    .unwrap_err()
    .to_string();
    assert!(
        error.contains("`--student-suite`: 2 given against 1"),
        "{error}"
    );
    let not_json = dir.path().join("bad.json");
    std::fs::write(&not_json, "{").unwrap();
    let error = compare(&[not_json], &[]).unwrap_err().to_string();
    assert!(
        error.contains("`--suite`") && error.contains("not JSON"),
        "{error}"
    );
}

#[test]
fn the_cli_names_a_missing_suite_before_timing_anything() {
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .current_dir(&repo)
        .args(["bench", "--no-large", "--suite", "/nonexistent/suite.json"])
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("`--suite`") && stderr.contains("/nonexistent/suite.json"),
        "{stderr}"
    );
}
