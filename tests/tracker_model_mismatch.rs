//! An association that cannot use the model (SORT on the heatmap of a `global` model, which has
//! none) is refused with a clear error before any frame is run: by `mcmot track` and by
//! `mcmot serve` at start-up, not on the first request.
mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn ok(output: std::process::Output) {
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

fn assert_names_the_mismatch(stderr: &str) {
    assert!(
        stderr.contains("sort-heatmap") && stderr.contains("needs a `bev` model"),
        "{stderr}"
    );
}

#[test]
fn sort_heatmap_on_a_global_model_is_refused_before_any_frame() {
    let dir = tempfile::tempdir().unwrap();
    let s = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    ok(common::mcmot(&[
        "init",
        "--config",
        "configs/model/tiny-global.toml",
        "--out",
        &s("global.safetensors"),
    ]));
    ok(common::mcmot(&[
        "synth",
        "--scene",
        "configs/scenes/wildtrack.toml",
        "--out",
        &s("data"),
        "--frames",
        "2",
        "--people",
        "2",
    ]));

    let track = common::mcmot(&[
        "track",
        "--model",
        &s("global.safetensors"),
        "--data",
        &s("data"),
        "--split",
        "all",
        "--tracker",
        "sort-heatmap",
        "--out",
        &s("pred"),
    ]);
    assert!(!track.status.success());
    assert_names_the_mismatch(&String::from_utf8_lossy(&track.stderr));
    assert!(
        !dir.path().join("pred/tracks_bev.csv").exists(),
        "nothing is written"
    );

    // Served with sort-heatmap, the server must not start on this model.
    let mut serve = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args([
            "serve",
            "--model",
            &s("global.safetensors"),
            "--listen",
            "127.0.0.1:0",
        ])
        .env("MCMOT_SERVE_TRACKER_KIND", "sort-heatmap")
        .current_dir(common::repo())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    while serve.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            serve.kill().unwrap();
            panic!("the server started on a model its tracker cannot use");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let output = serve.wait_with_output().unwrap();
    assert!(!output.status.success());
    assert_names_the_mismatch(&String::from_utf8_lossy(&output.stderr));
}
