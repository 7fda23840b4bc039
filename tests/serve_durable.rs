//! Durable sessions on the real binary: a server killed (SIGKILL) mid-sequence and started
//! again on its `state_dir`, and a session snapshot moved to a second server, both go on
//! with tracks equal to those of an uninterrupted run; bad snapshots are refused with 422 and
//! create nothing; a session's file goes when the session does; a timestep whose state cannot
//! be saved is refused (500 `state_not_saved`) and leaves the session as it was.
mod serve_support;

use mcmot::serve::persist::seal::SnapshotSeal;
use mcmot::serve::persist::snapshot::{self as snapshot_format, ModelIdentity};
use reqwest::blocking::Client;
use serde_json::Value;
use serve_support::spec::Spec;
use serve_support::*;
use sha2::{Digest, Sha256};
use std::path::Path;
use std::time::{Duration, Instant};

/// Timesteps each run posts: enough for tracks to start, stay and go inactive.
const STEPS: usize = 10;
/// Where a run is interrupted.
const SPLIT: usize = 5;
const OCTET_STREAM: &str = "application/octet-stream";

/// The answer of every timestep in `range` of the dataset: its timestep and tracks (the
/// timings differ from run to run).
fn post_steps(
    client: &Client,
    url: &str,
    session: &str,
    fixture: &Fixture,
    range: std::ops::Range<usize>,
) -> Vec<Value> {
    let dataset = fixture.dataset();
    dataset.frames[range]
        .iter()
        .map(|frame| {
            let images = frame_images(&dataset, frame.frame);
            let response = post_frame(
                client,
                url,
                session,
                form(&frame.frame.to_string(), &images),
            );
            let status = response.status();
            let answer: Value = response.json().unwrap();
            assert_eq!(status, 200, "{answer}");
            serde_json::json!({ "timestep": answer["timestep"], "tracks": answer["tracks"] })
        })
        .collect()
}

/// The answers of one uninterrupted run of the first `STEPS` timesteps, on a server without
/// a `state_dir`.
fn uninterrupted(fixture: &Fixture) -> Vec<Value> {
    let server = fixture.serve(&[]);
    let client = client();
    let session = open_session(&client, &server.url, &inline_session(&fixture.dataset()));
    let answers = post_steps(&client, &server.url, &session, fixture, 0..STEPS);
    assert_worth_comparing(&answers);
    answers
}

/// An interrupted run proves something only if the state at the interruption matters: a
/// track alive at `SPLIT - 1` that the later timesteps go on with, and a track that goes
/// inactive, so the tracker's state machine is in play. (A count of tracks is no guard: the
/// untrained model's queries all land on one spot, so it keeps about one track at a time.)
fn assert_worth_comparing(answers: &[Value]) {
    let track_ids = |answer: &Value| -> Vec<u64> {
        answer["tracks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t["track_id"].as_u64().unwrap())
            .collect()
    };
    let at_split = track_ids(&answers[SPLIT - 1]);
    assert!(
        answers[SPLIT..]
            .iter()
            .any(|a| track_ids(a).iter().any(|id| at_split.contains(id))),
        "no track lives across the interruption: {answers:?}"
    );
    assert!(
        answers
            .iter()
            .flat_map(|a| a["tracks"].as_array().unwrap())
            .any(|t| t["status"] == "inactive"),
        "no track goes inactive: {answers:?}"
    );
}

fn session_files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name.ends_with(".session"))
        .collect();
    names.sort();
    names
}

fn snapshot_of(client: &Client, url: &str, session: &str) -> Vec<u8> {
    let response = client
        .get(format!("{url}/v1/sessions/{session}/snapshot"))
        .send()
        .unwrap();
    assert_eq!(response.status(), 200);
    assert_eq!(response.headers()["content-type"], OCTET_STREAM);
    response.bytes().unwrap().to_vec()
}

/// The status and body of a `POST /v1/sessions/restore`.
fn restore(client: &Client, url: &str, snapshot: &[u8]) -> (u16, Value) {
    let response = client
        .post(format!("{url}/v1/sessions/restore"))
        .header("content-type", OCTET_STREAM)
        .body(snapshot.to_vec())
        .send()
        .unwrap();
    let status = response.status().as_u16();
    (status, response.json().unwrap())
}

#[test]
fn a_server_killed_mid_sequence_goes_on_from_its_state_dir_with_the_same_tracks() {
    let fixture = Fixture::new();
    let expected = uninterrupted(&fixture);
    let state_dir = fixture.dir.path().join("state");
    let settings = [("state_dir", state_dir.to_str().unwrap())];
    let client = client();

    let first = fixture.serve(&settings);
    let session = open_session(&client, &first.url, &inline_session(&fixture.dataset()));
    let mut answers = post_steps(&client, &first.url, &session, &fixture, 0..SPLIT);
    assert_eq!(session_files(&state_dir), [format!("{session}.session")]);
    drop(first); // SIGKILL: no shutdown, no last write.

    // A file that is no snapshot is named in the log and skipped; the start goes on.
    std::fs::write(state_dir.join("garbage.session"), b"not a snapshot").unwrap();
    let second = fixture.serve(&settings);
    let (status, info) = get_json(&client, &format!("{}/v1/sessions/{session}", second.url));
    assert_eq!(status, 200, "{info}");
    assert_eq!(info["frames_processed"].as_u64(), Some(SPLIT as u64));
    assert_eq!(info["last_timestep"], expected[SPLIT - 1]["timestep"]);
    let (_, tracks) = get_json(
        &client,
        &format!("{}/v1/sessions/{session}/tracks", second.url),
    );
    assert_eq!(tracks["tracks"], expected[SPLIT - 1]["tracks"]);
    answers.extend(post_steps(
        &client,
        &second.url,
        &session,
        &fixture,
        SPLIT..STEPS,
    ));
    assert_eq!(answers, expected);

    let response = client
        .delete(format!("{}/v1/sessions/{session}", second.url))
        .send()
        .unwrap();
    assert_eq!(response.status(), 204);
    // The worker closes the session after the answer: its file goes then.
    let deadline = Instant::now() + Duration::from_secs(30);
    while session_files(&state_dir) != ["garbage.session"] {
        assert!(Instant::now() < deadline, "{:?}", session_files(&state_dir));
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_restart_keeps_each_sessions_motion_features_and_tracks_on_as_if_uninterrupted() {
    // A model with association and appearance heads and a tracker that reads the motion head
    // and the embeddings: every step's detections depend on the motion features the session
    // kept from the step before, and its matches on the tracks' embeddings.
    let fixture = Fixture::with_association_heads();
    let expected = uninterrupted(&fixture);
    assert!(
        expected
            .iter()
            .any(|a| !a["tracks"].as_array().unwrap().is_empty()),
        "the random model's heatmap peaks make tracks"
    );
    let state_dir = fixture.dir.path().join("state");
    let settings = [("state_dir", state_dir.to_str().unwrap())];
    let client = client();

    let first = fixture.serve(&settings);
    let session = open_session(&client, &first.url, &inline_session(&fixture.dataset()));
    let mut answers = post_steps(&client, &first.url, &session, &fixture, 0..SPLIT);
    let snapshot = snapshot_of(&client, &first.url, &session);
    let model = SnapshotSeal::unkeyed(ModelIdentity(snapshot[12..44].try_into().unwrap()));
    let state = snapshot_format::decode(&snapshot, &model).unwrap();
    let motion = state
        .motion
        .expect("the snapshot carries the motion features");
    assert_eq!(motion.shape[..2], [1, 8], "tiny-bev-heads keeps 8 channels");
    assert_eq!(
        motion.values.len() as i64,
        motion.shape.iter().product::<i64>()
    );
    let tracks = serde_json::to_value(&state.tracker).unwrap();
    assert!(
        embeddings_of(&tracks).iter().any(|e| e.len() == 8),
        "the tracks carry the appearance head's 8-d embeddings: {tracks}"
    );
    drop(first); // SIGKILL: no shutdown, no last write.

    let second = fixture.serve(&settings);
    answers.extend(post_steps(
        &client,
        &second.url,
        &session,
        &fixture,
        SPLIT..STEPS,
    ));
    assert_eq!(answers, expected);
}

/// Every `embedding` array anywhere in `value`.
fn embeddings_of(value: &Value) -> Vec<Vec<Value>> {
    match value {
        Value::Object(map) => map
            .iter()
            .flat_map(|(key, v)| match (key.as_str(), v) {
                ("embedding", Value::Array(e)) => vec![e.clone()],
                _ => embeddings_of(v),
            })
            .collect(),
        Value::Array(items) => items.iter().flat_map(embeddings_of).collect(),
        _ => Vec::new(),
    }
}

#[test]
fn a_snapshot_moves_a_session_to_another_server_and_bad_snapshots_create_nothing() {
    let fixture = Fixture::new();
    let expected = uninterrupted(&fixture);
    let spec = Spec::load();
    let client = client();

    let first = fixture.serve(&[]);
    let session = open_session(&client, &first.url, &inline_session(&fixture.dataset()));
    let mut answers = post_steps(&client, &first.url, &session, &fixture, 0..SPLIT);
    let snapshot = snapshot_of(&client, &first.url, &session);
    spec.check_status("GET", "/v1/sessions/{id}/snapshot", 200, Some(OCTET_STREAM));
    let (status, body) = get_json(
        &client,
        &format!("{}/v1/sessions/nothing/snapshot", first.url),
    );
    spec.check_json("GET", "/v1/sessions/{id}/snapshot", status, &body);
    assert_eq!(
        (status, error_of(&body).0.as_str()),
        (404, "session_not_found")
    );
    drop(first);

    let second = fixture.serve(&[]);
    let url = second.url.as_str();
    let mut flipped = snapshot.clone();
    flipped[snapshot.len() / 2] ^= 0x01;
    let mut future = snapshot.clone();
    future[8..12].copy_from_slice(&(snapshot_format::FORMAT_VERSION + 1).to_le_bytes());
    // An older version's snapshot, checksummed as that server would have: its state has
    // what later versions added at their defaults, so it is still read.
    let mut older = snapshot[..snapshot.len() - 32].to_vec();
    older[8..12].copy_from_slice(&snapshot_format::OLDEST_READABLE_VERSION.to_le_bytes());
    let checksum = Sha256::digest(&older);
    older.extend_from_slice(&checksum);
    // Another model's snapshot, checksummed as that server would have.
    let mut foreign = snapshot[..snapshot.len() - 32].to_vec();
    foreign[12] ^= 0xff;
    let checksum = Sha256::digest(&foreign);
    foreign.extend_from_slice(&checksum);
    // A well-formed snapshot is still a client's input: it gets a new session's limits.
    let model = SnapshotSeal::unkeyed(ModelIdentity(snapshot[12..44].try_into().unwrap()));
    let mut huge = snapshot_format::decode(&snapshot, &model).unwrap();
    huge.record.area.xmax += 1e6;
    let huge = snapshot_format::encode(&huge, &model).unwrap();
    // A forged snapshot whose cameras a new session would refuse: one id twice.
    let mut twice = snapshot_format::decode(&snapshot, &model).unwrap();
    let mut cameras = twice.record.cameras.as_ref().clone();
    cameras.push(cameras[0].clone());
    twice.record.cameras = std::sync::Arc::new(cameras);
    let twice = snapshot_format::encode(&twice, &model).unwrap();
    for (name, bytes, code) in [
        ("one byte flipped", flipped, "snapshot_corrupt"),
        (
            "truncated",
            snapshot[..snapshot.len() / 2].to_vec(),
            "snapshot_truncated",
        ),
        ("empty", Vec::new(), "snapshot_truncated"),
        ("another version", future, "snapshot_version"),
        ("another model", foreign, "snapshot_foreign_model"),
        (
            "not a snapshot",
            b"{\"session_id\": 1}".to_vec(),
            "snapshot_invalid",
        ),
        ("an area over max_area_m", huge, "area_too_large"),
        ("a camera id twice", twice, "duplicate_camera"),
    ] {
        let (status, body) = restore(&client, url, &bytes);
        spec.check_json("POST", "/v1/sessions/restore", status, &body);
        assert_eq!(
            (status, error_of(&body)),
            (422, (code.to_owned(), Some("body".to_owned()))),
            "{name}: {body}"
        );
    }
    let (_, list) = get_json(&client, &format!("{url}/v1/sessions"));
    assert_eq!(
        list["sessions"],
        serde_json::json!([]),
        "no session was created"
    );

    let (status, info) = restore(&client, url, &older);
    spec.check_json("POST", "/v1/sessions/restore", status, &info);
    assert_eq!(status, 201, "{info}");
    assert_eq!(info["session_id"].as_str(), Some(session.as_str()));
    assert_eq!(info["frames_processed"].as_u64(), Some(SPLIT as u64));
    let (status, body) = restore(&client, url, &snapshot);
    spec.check_json("POST", "/v1/sessions/restore", status, &body);
    assert_eq!(
        (status, error_of(&body).0.as_str()),
        (409, "session_exists")
    );
    answers.extend(post_steps(&client, url, &session, &fixture, SPLIT..STEPS));
    assert_eq!(answers, expected);
}

#[test]
fn a_session_file_goes_when_its_session_expires() {
    let fixture = Fixture::new();
    let state_dir = fixture.dir.path().join("state");
    let server = fixture.serve(&[
        ("state_dir", state_dir.to_str().unwrap()),
        ("session_idle_timeout_s", "1"),
    ]);
    let client = client();
    let session = open_session(&client, &server.url, &inline_session(&fixture.dataset()));
    assert_eq!(
        session_files(&state_dir),
        [format!("{session}.session")],
        "an opened session is saved before its first timestep"
    );
    let deadline = Instant::now() + Duration::from_secs(30);
    while !session_files(&state_dir).is_empty() {
        assert!(
            Instant::now() < deadline,
            "the expired session's file stayed"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let (status, _) = get_json(&client, &format!("{}/v1/sessions/{session}", server.url));
    assert_eq!(status, 404);
}

#[test]
fn a_timestep_whose_state_cannot_be_saved_is_refused_and_changes_nothing() {
    let fixture = Fixture::new();
    let expected = uninterrupted(&fixture);
    let state_dir = fixture.dir.path().join("state");
    let server = fixture.serve(&[("state_dir", state_dir.to_str().unwrap())]);
    let client = client();
    let session = open_session(&client, &server.url, &inline_session(&fixture.dataset()));
    let mut answers = post_steps(&client, &server.url, &session, &fixture, 0..SPLIT);

    // The state directory becomes a plain file: no save can succeed.
    std::fs::remove_dir_all(&state_dir).unwrap();
    std::fs::write(&state_dir, b"in the way").unwrap();
    let dataset = fixture.dataset();
    let frame = dataset.frames[SPLIT].frame;
    let response = post_frame(
        &client,
        &server.url,
        &session,
        form(&frame.to_string(), &frame_images(&dataset, frame)),
    );
    let status = response.status().as_u16();
    let body: Value = response.json().unwrap();
    assert_eq!(status, 500, "{body}");
    assert_eq!(error_of(&body).0, "state_not_saved", "{body}");
    Spec::load().check_json("POST", "/v1/sessions/{id}/frames", status, &body);
    let (_, info) = get_json(&client, &format!("{}/v1/sessions/{session}", server.url));
    assert_eq!(
        info["frames_processed"].as_u64(),
        Some(SPLIT as u64),
        "{info}"
    );
    assert_eq!(info["last_timestep"], expected[SPLIT - 1]["timestep"]);

    // Once it can be saved again, the same timestep answers what it would have answered.
    std::fs::remove_file(&state_dir).unwrap();
    std::fs::create_dir(&state_dir).unwrap();
    answers.extend(post_steps(
        &client,
        &server.url,
        &session,
        &fixture,
        SPLIT..STEPS,
    ));
    assert_eq!(answers, expected);
    assert_eq!(session_files(&state_dir), [format!("{session}.session")]);
}

#[test]
fn a_delete_whose_state_cannot_be_removed_is_refused_and_the_session_stays() {
    let fixture = Fixture::new();
    let state_dir = fixture.dir.path().join("state");
    let server = fixture.serve(&[("state_dir", state_dir.to_str().unwrap())]);
    let client = client();
    let session = open_session(&client, &server.url, &inline_session(&fixture.dataset()));
    post_steps(&client, &server.url, &session, &fixture, 0..1);

    // A directory in the file's place: nothing, not even root, removes it as a file.
    let file = state_dir.join(format!("{session}.session"));
    std::fs::remove_file(&file).unwrap();
    std::fs::create_dir_all(file.join("in-the-way")).unwrap();
    let url = format!("{}/v1/sessions/{session}", server.url);
    let response = client.delete(&url).send().unwrap();
    let status = response.status().as_u16();
    let body: Value = response.json().unwrap();
    assert_eq!(
        (status, error_of(&body).0.as_str()),
        (500, "state_not_removed")
    );
    Spec::load().check_json("DELETE", "/v1/sessions/{id}", status, &body);
    assert_eq!(get_json(&client, &url).0, 200);

    std::fs::remove_dir_all(&file).unwrap();
    assert_eq!(client.delete(&url).send().unwrap().status(), 204);
    server.terminate();
    server.wait_exit();
    let server = fixture.serve(&[("state_dir", state_dir.to_str().unwrap())]);
    let (status, _) = get_json(&client, &format!("{}/v1/sessions/{session}", server.url));
    assert_eq!(status, 404);
    assert!(session_files(&state_dir).is_empty());
}
