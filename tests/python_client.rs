//! The Python client (clients/python) against the real `mcmot serve` with the bundled model:
//! its tests stream a synthetic dataset and must get the tracks `mcmot replay` got, send their
//! bearer token to a second server with `auth_tokens`, and `mypy --strict` passes on the
//! package and its tests.
mod serve_support;

use mcmot::dataset::Dataset;
use mcmot::serve::wire::CreateSession;
use serve_support::{checked, client_python, mcmot_stdout, path, repo, Server};
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_mcmot");
const SCENE: &str = "synth-trio";
/// The auth server's two tokens, comma-separated as MCMOT_SERVE_AUTH_TOKENS takes them.
const AUTH_TOKENS: &str = "client-test-token-a,client-test-token-b";

/// The venv's python with the client and what it imports here.
fn python() -> Command {
    client_python("httpx, mypy, av")
}

/// `mcmot serve` on 127.0.0.1 with a free port, the bundled model and its stored tracker;
/// `auth_tokens`: the MCMOT_SERVE_AUTH_TOKENS value, empty for auth off.
fn serve(scenes: &Path, auth_tokens: &str) -> Server {
    let mut command = Command::new(BIN);
    command
        .args(["serve", "--config", "configs/serve.toml"])
        .args(["--model", "models/default.safetensors"])
        .args(["--listen", "127.0.0.1:0"])
        .current_dir(repo())
        .env("MCMOT_THREADS", "1")
        .env("MCMOT_SERVE_SCENES_DIR", scenes)
        .env("MCMOT_SERVE_AUTH_TOKENS", auth_tokens)
        .env("RUST_LOG", "warn");
    Server::spawn(command)
}

#[test]
fn the_python_client_streams_a_dataset_as_replay_does_and_type_checks() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    mcmot_stdout(&[
        "synth",
        "--out",
        path(&data),
        "--frames",
        "8",
        "--people",
        "8",
        "--seed",
        "31",
        "--cameras",
        "C1,C3,C5",
    ]);
    // A configured scene with the dataset's own calibration, for sessions opened by name.
    let scenes = dir.path().join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    let own = std::fs::read_to_string(data.join("scene.toml")).unwrap();
    let own = own.replacen("name = \"wildtrack\"", &format!("name = \"{SCENE}\""), 1);
    let calibrations = data.join("calibrations").display().to_string();
    std::fs::write(
        scenes.join(format!("{SCENE}.toml")),
        format!("calibrations = {calibrations:?}\n{own}"),
    )
    .unwrap();
    let inline = dir.path().join("inline_session.json");
    let dataset = Dataset::open(&data, None).unwrap();
    std::fs::write(
        &inline,
        serde_json::to_string(&CreateSession::inline(&dataset)).unwrap(),
    )
    .unwrap();

    let server = serve(&scenes, "");
    let auth_server = serve(&scenes, AUTH_TOKENS);
    let replayed = dir.path().join("replayed");
    mcmot_stdout(&[
        "replay",
        "--server",
        &server.url,
        "--data",
        path(&data),
        "--split",
        "all",
        "--out",
        path(&replayed),
    ]);

    let output = python()
        .args([
            "-m",
            "unittest",
            "discover",
            "-v",
            "-s",
            "clients/python/tests",
        ])
        .env("MCMOT_URL", &server.url)
        .env("MCMOT_DATASET", &data)
        .env("MCMOT_SCENE", SCENE)
        .env("MCMOT_REPLAY_CSV", replayed.join("tracks_bev.csv"))
        .env("MCMOT_INLINE_SESSION", &inline)
        .env("MCMOT_AUTH_URL", &auth_server.url)
        .env("MCMOT_AUTH_TOKENS", AUTH_TOKENS)
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&output.stderr).into_owned();
    checked("the client's tests", output);
    assert!(
        report.trim_end().ends_with("OK") && !report.contains("skipped"),
        "every client test ran and passed:\n{report}"
    );
    for module in ["test_live_server.", "test_live_auth.", "test_offline."] {
        assert!(report.contains(module), "{module} ran:\n{report}");
    }
    drop(server);
    drop(auth_server);

    let mypy = python()
        .args(["-m", "mypy", "--strict", "--cache-dir"])
        .arg(dir.path().join("mypy-cache"))
        .args(["clients/python/src", "clients/python/tests"])
        .output()
        .unwrap();
    checked("mypy --strict on the client", mypy);
}
