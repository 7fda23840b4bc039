//! `mcmot synth` from the command line: a tiny scene end to end, and clear errors that name
//! the bad field.
mod common;

use mcmot::dataset::Dataset;
use std::process::Command;

fn synth(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .arg("synth")
        .args(args)
        .current_dir(common::repo())
        .output()
        .unwrap()
}

fn stderr(output: &std::process::Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

#[test]
fn writes_a_dataset_of_the_chosen_cameras_and_size() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tiny");
    let output = synth(&[
        "--out",
        out.to_str().unwrap(),
        "--frames",
        "3",
        "--seed",
        "4",
        "--width",
        "160",
        "--height",
        "90",
        "--people",
        "8",
        "--cameras",
        "C5,C1",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let dataset = Dataset::open(&out, None).unwrap();
    let names: Vec<&str> = dataset.cameras.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["C1", "C5"], "cameras stay in scene order");
    assert_eq!(dataset.frames.len(), 3);
    assert!(dataset
        .frames
        .iter()
        .all(|f| !f.persons.is_empty() && f.persons.len() <= 8));
    assert_eq!(dataset.load_image(10, 1).unwrap().dimensions(), (160, 90));
    // The calibration is written for the rendered size: the principal point scales with it.
    let full = common::wildtrack_cameras();
    let (small, big) = (&dataset.cameras[1].k, &full[4].k);
    assert!((small[(0, 2)] - big[(0, 2)] * 160.0 / 1920.0).abs() < 1e-9);
    assert!((small[(1, 1)] - big[(1, 1)] * 90.0 / 1080.0).abs() < 1e-9);
}

#[test]
fn bad_input_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let out = out.to_str().unwrap();
    let not_empty = common::repo().join("configs");
    let cases: [(&[&str], &str); 7] = [
        (
            &["--out", out, "--scene", "configs/scenes/nowhere.toml"],
            "nowhere.toml",
        ),
        (&["--out", out, "--frames", "0"], "`frames`"),
        (&["--out", out, "--width", "0"], "`width`"),
        (&["--out", out, "--people", "5000"], "`people`"),
        (&["--out", out, "--frame-interval=-1"], "`frame_interval`"),
        (&["--out", out, "--cameras", "C1,C9"], "no camera `C9`"),
        (&["--out", not_empty.to_str().unwrap()], "not empty"),
    ];
    for (args, message) in cases {
        let output = synth(args);
        assert!(!output.status.success(), "{args:?} should fail");
        assert!(
            stderr(&output).contains(message),
            "{args:?}: {}",
            stderr(&output)
        );
    }
}

#[test]
fn the_default_scene_outside_the_repository_says_what_to_do() {
    let dir = tempfile::tempdir().unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(["synth", "--out", "data", "--frames", "1"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = stderr(&output);
    assert!(stderr.contains("configs/scenes/wildtrack.toml"), "{stderr}");
    assert!(stderr.contains("repository's root"), "{stderr}");
    assert!(!dir.path().join("data").exists());
}
