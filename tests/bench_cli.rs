//! `mcmot bench --json` end to end on a tiny model and its separable student: every published
//! key is there and finite, and the PyTorch eager reference computes our outputs (timings
//! themselves are not asserted).
use std::path::PathBuf;
use std::process::Command;

const KEYS: [&str; 9] = [
    "model_step_ms",
    "pytorch_step_ms",
    "ratio_vs_pytorch",
    "matmul_gflops",
    "model_gflops",
    "http_step_ms",
    "http_overhead_fraction",
    "timesteps_per_s",
    "timesteps_per_s_8",
];

#[test]
fn bench_json_has_every_number_and_the_reference_agrees() {
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let out = tempfile::tempdir().unwrap();
    let tiny = std::fs::read_to_string(repo.join("configs/model/tiny-bev.toml")).unwrap();
    let student_config = out.path().join("tiny-bev-separable.toml");
    std::fs::write(
        &student_config,
        tiny.replace("kind = \"light\"", "kind = \"separable\""),
    )
    .unwrap();
    let student = out.path().join("student.safetensors");
    // The suites' results are read, not run: one row each, the student 2 points down.
    let suite = |name: &str, idf1: f64| {
        let path = out.path().join(name);
        let row = serde_json::json!({"key": "clean", "status": "ok", "synth_seed": 20010,
            "frames": 100, "bev": {"1.0": {"idf1": idf1}}});
        std::fs::write(&path, serde_json::json!({"scenarios": [row]}).to_string()).unwrap();
        path
    };
    let teacher_suite = suite("teacher-suite.json", 0.95);
    let student_suite = suite("student-suite.json", 0.93);
    let made = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(["init", "--config"])
        .arg(&student_config)
        .arg("--out")
        .arg(&student)
        .output()
        .unwrap();
    assert!(made.status.success(), "init: {made:?}");
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .current_dir(&repo)
        .args([
            "bench",
            "--config",
            "configs/model/tiny-bev.toml",
            "--no-large",
        ])
        .args([
            "--runs",
            "2",
            "--warmup",
            "0",
            "--http-steps",
            "2",
            "--threads",
            "1",
        ])
        .arg("--student")
        .arg(&student)
        .arg("--suite")
        .arg(&teacher_suite)
        .arg("--student-suite")
        .arg(&student_suite)
        .arg("--out")
        .arg(out.path())
        .arg("--json")
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "mcmot bench failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    for key in KEYS {
        let value = report[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{key} missing"));
        assert!(value.is_finite(), "{key} = {value}");
    }
    for key in [
        "model_step_ms",
        "pytorch_step_ms",
        "matmul_gflops",
        "timesteps_per_s_8",
    ] {
        assert!(
            report[key].as_f64().unwrap() > 0.0,
            "{key} must be positive"
        );
    }
    let reference = &report["measurements"]["pytorch"];
    assert_eq!(reference["parity_failures"], serde_json::json!([]));
    for (output, diff) in reference["max_abs_diff"].as_object().unwrap() {
        assert!(diff.as_f64().unwrap() < 1e-3, "{output} differs by {diff}");
    }
    let gmac = |report: &serde_json::Value| report["backbone_gmac_per_camera"].as_f64().unwrap();
    assert!(gmac(&report["student"]) < gmac(&report));
    let gflop = |report: &serde_json::Value| report["model_gflop"].as_f64().unwrap();
    assert!(0.0 < gflop(&report["student"]) && gflop(&report["student"]) < gflop(&report));
    for key in [
        "model_step_ms",
        "http_step_ms",
        "timesteps_per_s",
        "timesteps_per_s_8",
        "end_to_end_vs_pytorch",
    ] {
        let value = report["student"][key].as_f64();
        assert!(
            value.is_some_and(|v| v.is_finite() && v > 0.0),
            "student {key} = {value:?}"
        );
    }
    assert_eq!(report["suite_mean_idf1"], 0.95);
    assert_eq!(report["student"]["suite_mean_idf1"], 0.93);
    let http = &report["measurements"]["http_concurrent"];
    assert_eq!(http["sessions"], 8);
    assert_eq!(http["step"]["runs"], 8, "8 sessions x 1 timed step each");
}

#[test]
fn a_python_without_the_reference_requirements_names_make_bench() {
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .current_dir(&repo)
        .args(["bench", "--python", "/nonexistent/python", "--no-large"])
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("make bench"), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "one line: {stderr}");
}
