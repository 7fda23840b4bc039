//! A newcomer's two ways to track, with no flags at all: `mcmot track` on a sequence and the
//! bundled service (`configs/serve.toml`, the bundled model) replaying it write the same files.
use std::path::{Path, PathBuf};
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
    let data = synth_sequence(dir.path());
    assert_track_equals_replay(dir.path(), &data);
}

/// A camera that dropped some frames (its image files are absent there): `mcmot track`
/// tracks those frames from the other cameras, as the service does for a timestep that
/// leaves the camera out, and the two still write the same files.
#[test]
fn a_camera_that_drops_frames_is_left_out_alike_by_track_and_the_service() {
    let dir = tempfile::tempdir().unwrap();
    let data = synth_sequence(dir.path());
    for frame in [1, 3] {
        let image = std::fs::read_dir(data.join("Image_subsets/C4"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| {
                p.file_stem()
                    .and_then(|s| s.to_str())
                    .is_some_and(|s| s.parse::<u32>().ok() == Some(frame * 5))
            })
            .unwrap_or_else(|| panic!("C4 has an image at frame {}", frame * 5));
        std::fs::remove_file(image).unwrap();
    }
    assert_track_equals_replay(dir.path(), &data);
}

/// Five frames of twelve people seen by three cameras, under `dir/data`.
fn synth_sequence(dir: &Path) -> PathBuf {
    let data = dir.join("data");
    run_ok(&[
        "synth",
        "--out",
        data.to_str().unwrap(),
        "--frames",
        "5",
        "--seed",
        "41",
        "--people",
        "12",
        "--cameras",
        "C1,C4,C6",
    ]);
    data
}

/// `mcmot replay` through the bundled service exactly as `make demo` starts it, and `mcmot
/// track` with no flags, write the same files of `data`.
fn assert_track_equals_replay(dir: &Path, data: &Path) {
    let data_arg = data.to_str().unwrap();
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
    let (replayed, tracked) = (dir.join("replayed"), dir.join("tracked"));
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
