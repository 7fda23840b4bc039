//! `mcmot replay` through the server writes exactly the files `mcmot track` writes on the
//! same model and data (the service adds no drift), and SIGTERM during a replay lets the
//! requests in flight finish before the server exits 0.
mod common;
mod serve_support;

use common::files_under;
use serve_support::*;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn replay_through_the_server_writes_the_files_track_writes() {
    let fixture = Fixture::new();
    let server = fixture.serve(&[]);
    let replayed = fixture.dir.path().join("replayed");
    let tracked = fixture.dir.path().join("tracked");
    run_ok(&[
        "replay",
        "--server",
        &server.url,
        "--data",
        path(&fixture.data),
        "--split",
        "all",
        "--out",
        path(&replayed),
    ]);
    run_ok(&[
        "track",
        "--model",
        path(&fixture.checkpoint),
        "--data",
        path(&fixture.data),
        "--split",
        "all",
        "--out",
        path(&tracked),
        "--det-thresh",
        THRESHOLD,
        "--track-thresh",
        THRESHOLD,
        "--reid-thresh",
        THRESHOLD,
    ]);
    let (replayed_files, tracked_files) = (files_under(&replayed), files_under(&tracked));
    let names: Vec<&str> = tracked_files.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["mot/C1.txt", "mot/C5.txt", "tracks_bev.csv"]);
    let rows = String::from_utf8(tracked_files[2].1.clone())
        .unwrap()
        .lines()
        .count()
        - 1;
    assert!(
        rows > 5,
        "a comparison worth making needs tracks: {rows} rows"
    );
    for ((name, replay_bytes), (_, track_bytes)) in replayed_files.iter().zip(&tracked_files) {
        assert!(
            replay_bytes == track_bytes,
            "{name} differs between replay and track"
        );
    }
    assert_eq!(replayed_files.len(), tracked_files.len());
    // The service's answers score like any prediction directory; the session was closed.
    run_ok(&[
        "eval",
        "--data",
        path(&fixture.data),
        "--pred",
        path(&replayed),
        "--split",
        "all",
    ]);
    let (_, sessions) = get_json(&client(), &format!("{}/v1/sessions", server.url));
    assert!(sessions["sessions"].as_array().unwrap().is_empty());
}

/// A frames request whose body is held back until the server has started on it.
fn multipart_request(
    host: &str,
    session: &str,
    timestep: u32,
    images: &[(String, Vec<u8>)],
) -> (Vec<u8>, Vec<u8>) {
    let boundary = "mcmotTestBoundary";
    let mut body = Vec::new();
    write!(
        body,
        "--{boundary}\r\nContent-Disposition: form-data; name=\"timestep\"\r\n\r\n{timestep}\r\n"
    )
    .unwrap();
    for (camera, bytes) in images {
        write!(
            body,
            "--{boundary}\r\nContent-Disposition: form-data; name=\"{camera}\"; filename=\"{camera}.png\"\r\nContent-Type: image/png\r\n\r\n"
        )
        .unwrap();
        body.extend_from_slice(bytes);
        body.extend_from_slice(b"\r\n");
    }
    write!(body, "--{boundary}--\r\n").unwrap();
    let head = format!(
        "POST /v1/sessions/{session}/frames HTTP/1.1\r\nHost: {host}\r\nContent-Type: multipart/form-data; boundary={boundary}\r\nContent-Length: {}\r\nExpect: 100-continue\r\n\r\n",
        body.len()
    );
    (head.into_bytes(), body)
}

#[test]
fn sigterm_during_a_replay_answers_requests_in_flight_and_exits_0() {
    let fixture = Fixture::new();
    let dataset = fixture.dataset();
    let server = fixture.serve(&[]);
    let client = client();
    let held_session = open_session(&client, &server.url, &inline_session(&dataset));

    let mut replay = Command::new(BIN)
        .args([
            "replay",
            "--server",
            &server.url,
            "--data",
            path(&fixture.data),
            "--split",
            "all",
        ])
        .args(["--out", path(&fixture.dir.path().join("replayed"))])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let (_, list) = get_json(&client, &format!("{}/v1/sessions", server.url));
        let replaying = list["sessions"]
            .as_array()
            .unwrap()
            .iter()
            .any(|s| s["frames_processed"].as_u64() >= Some(2));
        if replaying {
            break;
        }
        assert!(Instant::now() < deadline, "the replay did not get going");
        std::thread::sleep(Duration::from_millis(20));
    }

    // A request the server is reading when the signal comes: its 100 Continue proves it.
    let host = server.url.trim_start_matches("http://").to_owned();
    let mut stream = TcpStream::connect(&host).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(60)))
        .unwrap();
    let frame = dataset.frames[0].frame;
    let (head, body) =
        multipart_request(&host, &held_session, frame, &frame_images(&dataset, frame));
    stream.write_all(&head).unwrap();
    let mut interim = [0u8; 25];
    stream.read_exact(&mut interim).unwrap();
    assert!(
        interim.starts_with(b"HTTP/1.1 100 Continue"),
        "{}",
        String::from_utf8_lossy(&interim)
    );

    server.terminate();
    stream.write_all(&body).unwrap();
    let mut answer = String::new();
    stream.read_to_string(&mut answer).unwrap();
    let answer = answer.trim_start_matches("\r\n");
    assert!(
        answer.starts_with("HTTP/1.1 200 OK"),
        "the request in flight was answered: {answer}"
    );
    assert!(
        answer.contains(&format!("\"timestep\":{frame}")),
        "{answer}"
    );

    let status = server.wait_exit();
    assert!(status.success(), "mcmot serve exited with {status}");
    // The replay's own requests were answered or refused, never left hanging.
    assert!(
        wait_bounded(&mut replay, Duration::from_secs(60)).is_some(),
        "the replay hung"
    );
}

#[test]
fn a_request_that_outlives_the_shutdown_deadline_does_not_hold_the_server() {
    let fixture = Fixture::new();
    let dataset = fixture.dataset();
    let server = fixture.serve(&[("shutdown_timeout_s", "1")]);
    let client = client();
    let session = open_session(&client, &server.url, &inline_session(&dataset));
    // A request whose body never comes: the server is reading it when the signal arrives.
    let host = server.url.trim_start_matches("http://").to_owned();
    let mut stream = TcpStream::connect(&host).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(60)))
        .unwrap();
    let frame = dataset.frames[0].frame;
    let (head, _) = multipart_request(&host, &session, frame, &frame_images(&dataset, frame));
    stream.write_all(&head).unwrap();
    let mut interim = [0u8; 25];
    stream.read_exact(&mut interim).unwrap();
    assert!(interim.starts_with(b"HTTP/1.1 100 Continue"));
    let signalled = Instant::now();
    server.terminate();
    let status = server.wait_exit();
    let waited = signalled.elapsed();
    assert!(
        !status.success(),
        "exiting with a request unanswered is a failure: {status}"
    );
    assert!(
        waited >= Duration::from_secs(1) && waited < Duration::from_secs(30),
        "exited {waited:?} after the signal, with a 1 s deadline"
    );
}
