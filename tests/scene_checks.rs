//! A scene that does not fit the images or the calibration it is used with is refused, by
//! `synth`, `track`, `eval` and `serve`, with one line that says what differs and what to
//! do; a scene that fits still works.
mod common;

use common::{mcmot, repo};
use std::path::{Path, PathBuf};
use std::process::Output;

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn failure(output: Output) -> String {
    assert!(!output.status.success(), "the command succeeded");
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert_eq!(
        stderr.trim().lines().count(),
        1,
        "one line, not a trace: {stderr}"
    );
    stderr
}

fn success(output: Output) -> String {
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// The bundled WILDTRACK scene with `edit` applied, written to `dir/name.toml`, its
/// calibration directory absolute.
fn edited_wildtrack(dir: &Path, name: &str, edit: impl Fn(&mut toml::Table)) -> PathBuf {
    let text = std::fs::read_to_string(common::scene_config("wildtrack")).unwrap();
    let mut scene: toml::Table = toml::from_str(&text).unwrap();
    let calibrations = repo().join("configs/scenes/wildtrack/calibrations");
    scene.insert("calibrations".into(), s(&calibrations).into());
    edit(&mut scene);
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, toml::to_string(&scene).unwrap()).unwrap();
    file
}

/// Two frames of the bundled scene rendered at synth's default 480x270, with their
/// calibration in metres and their own scene.toml.
fn synth_dataset(dir: &Path) -> PathBuf {
    let data = dir.join("data");
    success(mcmot(&[
        "synth",
        "--out",
        s(&data),
        "--frames",
        "2",
        "--people",
        "4",
    ]));
    data
}

#[test]
fn synth_refuses_a_scene_whose_calibration_has_other_units_or_image_size() {
    let dir = tempfile::tempdir().unwrap();
    let metres = edited_wildtrack(dir.path(), "metres", |scene| {
        scene.insert("metres_per_unit".into(), 1.0.into());
    });
    let out = dir.path().join("out");
    let message = failure(mcmot(&["synth", "--scene", s(&metres), "--out", s(&out)]));
    assert!(
        message.contains("metres_per_unit") && message.contains("other units"),
        "{message}"
    );
    let small = edited_wildtrack(dir.path(), "small", |scene| {
        scene.insert("image_width".into(), 480.into());
        scene.insert("image_height".into(), 270.into());
    });
    let message = failure(mcmot(&["synth", "--scene", s(&small), "--out", s(&out)]));
    assert!(
        message.contains("principal point") && message.contains("480x270"),
        "{message}"
    );
    assert!(!out.exists(), "nothing is written");
}

#[test]
fn track_and_eval_refuse_a_scene_of_other_images_and_units_and_take_a_fitting_one() {
    let dir = tempfile::tempdir().unwrap();
    let data = synth_dataset(dir.path());
    let wildtrack = common::scene_config("wildtrack");
    let model = repo().join("models/default.safetensors");
    let pred = dir.path().join("pred");
    let track = |scene: &Path| {
        mcmot(&[
            "track",
            "--model",
            s(&model),
            "--data",
            s(&data),
            "--split",
            "all",
            "--out",
            s(&pred),
            "--scene",
            s(scene),
        ])
    };
    // The dataset's own scene.toml says 480x270 and metres.
    let message = failure(track(&wildtrack));
    for named in [
        "480x270",
        "1920x1080",
        "metres_per_unit 0.01",
        "leave out --scene",
    ] {
        assert!(message.contains(named), "{named}: {message}");
    }
    let eval = |scene: &Path| {
        mcmot(&[
            "eval",
            "--data",
            s(&data),
            "--pred",
            s(&pred),
            "--split",
            "all",
            "--scene",
            s(scene),
        ])
    };
    let message = failure(eval(&wildtrack));
    assert!(message.contains("1920x1080"), "{message}");
    // Without its scene.toml the images and the calibration themselves disagree with it.
    let own = data.join("scene.toml");
    let kept = dir.path().join("own-scene.toml");
    std::fs::rename(&own, &kept).unwrap();
    let message = failure(track(&wildtrack));
    assert!(
        message.contains("480x270") && message.contains("calibrated for 1920x1080")
            || message.contains("other units"),
        "{message}"
    );
    // The scene the data was made with works, given or found.
    let stdout = success(track(&kept));
    assert!(stdout.contains("tracked 2 frames"), "{stdout}");
    std::fs::rename(&kept, &own).unwrap();
    success(eval(&own));
}

#[test]
fn serve_refuses_to_start_with_a_scene_whose_calibration_has_other_units() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = dir.path().join("scenes");
    std::fs::create_dir(&scenes).unwrap();
    edited_wildtrack(&scenes, "metres", |scene| {
        scene.insert("metres_per_unit".into(), 1.0.into());
    });
    let mut server = std::process::Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(["serve", "--listen", "127.0.0.1:0"])
        .env("MCMOT_SERVE_SCENES_DIR", &scenes)
        .current_dir(repo())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // A server that started anyway would never exit: it is stopped, and the test fails.
    let started = std::time::Instant::now();
    while server.try_wait().unwrap().is_none() {
        if started.elapsed() > std::time::Duration::from_secs(60) {
            server.kill().unwrap();
            server.wait().unwrap();
            panic!("serve started with a scene in the wrong units");
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let message = failure(server.wait_with_output().unwrap());
    assert!(
        message.contains("metres_per_unit") && message.contains("metres.toml"),
        "{message}"
    );
}
