//! `snapshot_key` on the real binary: a keyed server signs its snapshots and takes only those
//! its key signed (an edit re-checksummed by a forger without the key, or a snapshot of an
//! unkeyed server, is 422 `snapshot_forged`); session owners are keyed digests of their
//! tokens, the same on every replica sharing the key; and a snapshot signed with the key is
//! still checked as a new session would be (cameras twice, unnamed, or out of range: 422),
//! with a key or without. A session saved in `state_dir` comes back only under the same key.
mod serve_support;

use mcmot::serve::persist::seal::{SnapshotKey, SnapshotSeal};
use mcmot::serve::persist::snapshot::{self as snapshot_format, ModelIdentity, SessionState};
use reqwest::blocking::Client;
use serde_json::Value;
use serve_support::spec::Spec;
use serve_support::*;
use sha2::{Digest, Sha256};

const KEY: &str = "replicas-share-this-key";
const TOKEN: &str = "token-3f9c1e";
const OCTET_STREAM: &str = "application/octet-stream";
const TRAILER: usize = 32;

fn keyed_settings() -> Vec<(&'static str, &'static str)> {
    vec![("snapshot_key", KEY), ("auth_tokens", TOKEN)]
}

fn bearer() -> String {
    format!("Bearer {TOKEN}")
}

fn open(client: &Client, url: &str, fixture: &Fixture) -> String {
    let response = client
        .post(format!("{url}/v1/sessions"))
        .header("authorization", bearer())
        .json(&inline_session(&fixture.dataset()))
        .send()
        .unwrap();
    assert_eq!(response.status(), 201);
    let info: Value = response.json().unwrap();
    info["session_id"].as_str().unwrap().to_owned()
}

fn snapshot_of(client: &Client, url: &str, session: &str) -> Vec<u8> {
    let response = client
        .get(format!("{url}/v1/sessions/{session}/snapshot"))
        .header("authorization", bearer())
        .send()
        .unwrap();
    assert_eq!(response.status(), 200);
    response.bytes().unwrap().to_vec()
}

fn restore(client: &Client, url: &str, snapshot: &[u8]) -> (u16, Value) {
    let response = client
        .post(format!("{url}/v1/sessions/restore"))
        .header("authorization", bearer())
        .header("content-type", OCTET_STREAM)
        .body(snapshot.to_vec())
        .send()
        .unwrap();
    let status = response.status().as_u16();
    (status, response.json().unwrap())
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn seals(snapshot: &[u8]) -> (SnapshotSeal, SnapshotSeal) {
    let model = ModelIdentity(snapshot[12..44].try_into().unwrap());
    let keyed = SnapshotSeal {
        model,
        key: Some(SnapshotKey::new(KEY)),
    };
    (keyed, SnapshotSeal::unkeyed(model))
}

/// Snapshots a new session would refuse, each sealed with `seal` (by one who holds the key,
/// when it has one): (what, bytes, code).
fn bad_cameras(
    state: &SessionState,
    seal: &SnapshotSeal,
) -> Vec<(&'static str, Vec<u8>, &'static str)> {
    let with = |edit: &dyn Fn(&mut Vec<mcmot::geometry::Camera>)| {
        let mut state = state.clone();
        let mut cameras = state.record.cameras.as_ref().clone();
        edit(&mut cameras);
        state.record.cameras = std::sync::Arc::new(cameras);
        snapshot_format::encode(&state, seal).unwrap()
    };
    vec![
        (
            "a camera twice",
            with(&|c| {
                let first = c[0].clone();
                c.push(first)
            }),
            "duplicate_camera",
        ),
        (
            "an empty camera name",
            with(&|c| c[0].name.clear()),
            "invalid_calibration",
        ),
        (
            "a camera 1e12 m away",
            with(&|c| c[0].tvec.z = 1e12),
            "invalid_calibration",
        ),
        (
            "a rotation of 1e300 rad",
            with(&|c| c[0].rvec.x = 1e300),
            "invalid_calibration",
        ),
    ]
}

fn assert_refused(client: &Client, url: &str, spec: &Spec, cases: Vec<(&str, Vec<u8>, &str)>) {
    for (what, bytes, code) in cases {
        let (status, body) = restore(client, url, &bytes);
        spec.check_json("POST", "/v1/sessions/restore", status, &body);
        assert_eq!(
            (status, error_of(&body)),
            (422, (code.to_owned(), Some("body".to_owned()))),
            "{what}: {body}"
        );
    }
}

#[test]
fn a_keyed_server_takes_only_what_its_key_signed_and_replicas_agree_on_owners() {
    let fixture = Fixture::new();
    let spec = Spec::load();
    let client = client();
    let first = fixture.serve(&keyed_settings());
    let session = open(&client, &first.url, &fixture);
    let snapshot = snapshot_of(&client, &first.url, &session);
    let (keyed, unkeyed) = seals(&snapshot);
    let state = snapshot_format::decode(&snapshot, &keyed).expect("signed with the key");
    let owner = state.record.owner.clone().unwrap();
    assert_ne!(
        owner,
        hex(&Sha256::digest(TOKEN)),
        "the owner is a keyed digest"
    );
    assert!(!owner.contains(TOKEN));
    drop(first);

    let second = fixture.serve(&keyed_settings());
    let url = second.url.as_str();
    // A forger without the key: one payload byte changed, the checksum recomputed.
    let mut edited = snapshot[..snapshot.len() - TRAILER].to_vec();
    edited[60] ^= 0x01;
    let checksum = Sha256::digest(&edited);
    edited.extend_from_slice(&checksum);
    let mut flipped = snapshot.clone();
    flipped[60] ^= 0x01;
    let mut cases = vec![
        ("edited, re-checksummed", edited, "snapshot_forged"),
        ("one byte flipped", flipped, "snapshot_forged"),
        (
            "made without the key",
            snapshot_format::encode(&state, &unkeyed).unwrap(),
            "snapshot_forged",
        ),
    ];
    // Whoever holds the key gets past the MAC, not past a new session's checks.
    cases.extend(bad_cameras(&state, &keyed));
    assert_refused(&client, url, &spec, cases);

    let (status, info) = restore(&client, url, &snapshot);
    assert_eq!(status, 201, "{info}");
    let again = snapshot_format::decode(&snapshot_of(&client, url, &session), &keyed).unwrap();
    assert_eq!(
        again.record.owner.as_deref(),
        Some(owner.as_str()),
        "a replica with the same key digests the token to the same owner"
    );
}

#[test]
fn without_a_key_snapshots_are_checksummed_and_bad_cameras_still_refused() {
    let fixture = Fixture::new();
    let spec = Spec::load();
    let client = client();
    let server = fixture.serve(&[("auth_tokens", TOKEN)]);
    let session = open(&client, &server.url, &fixture);
    let snapshot = snapshot_of(&client, &server.url, &session);
    let (keyed, unkeyed) = seals(&snapshot);
    let state = snapshot_format::decode(&snapshot, &unkeyed).expect("checksummed");
    assert_eq!(
        state.record.owner.as_deref(),
        Some(hex(&Sha256::digest(TOKEN)).as_str())
    );
    let mut cases = vec![(
        "signed with a key this server has not",
        snapshot_format::encode(&state, &keyed).unwrap(),
        "snapshot_corrupt",
    )];
    cases.extend(bad_cameras(&state, &unkeyed));
    assert_refused(&client, &server.url, &spec, cases);
}

fn session_status(client: &Client, url: &str, session: &str) -> u16 {
    client
        .get(format!("{url}/v1/sessions/{session}"))
        .header("authorization", bearer())
        .send()
        .unwrap()
        .status()
        .as_u16()
}

#[test]
fn a_saved_session_comes_back_only_on_a_server_with_the_same_key_and_stays_its_owners() {
    let fixture = Fixture::new();
    let state_dir = fixture.dir.path().join("state");
    let dir = state_dir.to_str().unwrap();
    let mut settings = keyed_settings();
    settings.push(("state_dir", dir));
    let client = client();
    let first = fixture.serve(&settings);
    let session = open(&client, &first.url, &fixture);
    drop(first); // SIGKILL

    // Another key's server leaves the file unrestored (logged by name), and untouched.
    let other = fixture.serve(&[
        ("snapshot_key", "another-replica-key"),
        ("auth_tokens", TOKEN),
        ("state_dir", dir),
    ]);
    assert_eq!(session_status(&client, &other.url, &session), 404);
    drop(other);

    // The same key: the session is back, and the token digests to the owner it had.
    let second = fixture.serve(&settings);
    assert_eq!(session_status(&client, &second.url, &session), 200);
}

/// The stderr of an `mcmot serve` with `key` that stops before serving: its model is missing.
fn start_up_log(fixture: &Fixture, key: Option<&str>) -> String {
    let mut command = std::process::Command::new(BIN);
    command
        .args(["serve", "--config"])
        .arg(repo().join("configs/serve.toml"))
        .args(["--listen", "127.0.0.1:0", "--model"])
        .arg(fixture.dir.path().join("missing.safetensors"))
        .env("MCMOT_SERVE_SCENES_DIR", &fixture.scenes)
        .env("RUST_LOG", "warn");
    if let Some(key) = key {
        command.env("MCMOT_SERVE_SNAPSHOT_KEY", key);
    }
    let output = command.output().unwrap();
    assert!(!output.status.success(), "served without a model");
    String::from_utf8_lossy(&output.stderr).into_owned()
}

#[test]
fn without_a_key_the_server_warns_and_a_short_key_stops_it_naming_the_field() {
    let fixture = Fixture::new();
    let unkeyed = start_up_log(&fixture, None);
    assert!(
        unkeyed.contains("not authenticated"),
        "warns of unsigned snapshots: {unkeyed}"
    );
    let keyed = start_up_log(&fixture, Some(KEY));
    assert!(!keyed.contains("not authenticated"), "{keyed}");
    assert!(!keyed.contains(KEY), "the key is never logged: {keyed}");
    let short = start_up_log(&fixture, Some("short"));
    assert!(
        short.contains("snapshot_key") && short.contains("16 bytes"),
        "{short}"
    );
}
