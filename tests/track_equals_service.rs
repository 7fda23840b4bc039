//! A newcomer's two ways to track, with no flags at all: `mcmot track` on a sequence and the
//! bundled service (`configs/serve.toml`, the bundled model) replaying it write the same files.
use std::process::Command;

mod common;
mod serve_support;

use common::{files_under, repo};
use serve_support::Server;

const BIN: &str = env!("CARGO_BIN_EXE_mcmot");

fn run_ok(args: &[&str]) {
    let output = Command::new(BIN)
        .args(args)
        .current_dir(repo())
        .env("MCMOT_THREADS", "1")
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "mcmot {args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
}

#[test]
fn track_with_no_flags_writes_what_the_bundled_service_answers() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let data_arg = data.to_str().unwrap();
    run_ok(&[
        "synth",
        "--out",
        data_arg,
        "--frames",
        "5",
        "--seed",
        "41",
        "--people",
        "12",
        "--cameras",
        "C1,C4,C6",
    ]);
    // The bundled service exactly as `make demo` starts it, on a free port.
    let mut command = Command::new(BIN);
    command
        .args([
            "serve",
            "--config",
            "configs/serve.toml",
            "--listen",
            "127.0.0.1:0",
        ])
        .current_dir(repo())
        .env("MCMOT_THREADS", "1")
        .env("RUST_LOG", "warn");
    let server = Server::spawn(command);
    let url = server.url.clone();
    let (replayed, tracked) = (dir.path().join("replayed"), dir.path().join("tracked"));
    let replay = Command::new(BIN)
        .args([
            "replay", "--server", &url, "--data", data_arg, "--split", "all", "--out",
        ])
        .arg(&replayed)
        .output()
        .unwrap();
    drop(server);
    assert!(
        replay.status.success(),
        "{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    run_ok(&[
        "track",
        "--model",
        "models/default.safetensors",
        "--data",
        data_arg,
        "--split",
        "all",
        "--out",
        tracked.to_str().unwrap(),
    ]);
    let (from_service, from_track) = (files_under(&replayed), files_under(&tracked));
    let names: Vec<&str> = from_track.iter().map(|(n, _)| n.as_str()).collect();
    assert!(names.contains(&"tracks_bev.csv"), "{names:?}");
    let rows = String::from_utf8_lossy(
        &from_track
            .iter()
            .find(|f| f.0 == "tracks_bev.csv")
            .unwrap()
            .1,
    )
    .lines()
    .count();
    assert!(
        rows > 20,
        "the bundled model tracks people here: {rows} rows"
    );
    assert_eq!(
        from_service.iter().map(|f| &f.0).collect::<Vec<_>>(),
        from_track.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((name, a), (_, b)) in from_service.iter().zip(&from_track) {
        assert!(
            a == b,
            "{name} differs between the service and `mcmot track`"
        );
    }
}
