//! Real cameras on the service (docs/real-cameras.md): a timestep may leave cameras out and is
//! tracked from those it has, and timestamps set the tracker's time step; each rule's answer
//! is checked against api/openapi.yaml, and the last timestamp survives a restart.
mod serve_support;

use reqwest::blocking::{multipart, Client};
use serde_json::Value;
use serve_support::spec::Spec;
use serve_support::*;

const FRAMES_PATH: &str = "/v1/sessions/{id}/frames";

/// Posts `parts` as timestep `timestep`, with `timestamp` when given; the status and body.
fn post(
    client: &Client,
    url: &str,
    session: &str,
    timestep: usize,
    timestamp: Option<&str>,
    parts: &[(String, Vec<u8>)],
) -> (u16, Value) {
    let mut body: multipart::Form = form(&timestep.to_string(), parts);
    if let Some(seconds) = timestamp {
        body = body.text("timestamp", seconds.to_owned());
    }
    let response = post_frame(client, url, session, body);
    let status = response.status().as_u16();
    (status, response.json().unwrap())
}

fn cameras_used(answer: &Value) -> Vec<&str> {
    answer["cameras_used"]
        .as_array()
        .unwrap_or_else(|| panic!("no cameras_used: {answer}"))
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect()
}

#[test]
fn a_timestep_may_leave_cameras_out_and_the_session_and_metrics_count_it() {
    let fixture = Fixture::new();
    let dataset = fixture.dataset();
    let server = fixture.serve(&[]);
    let (client, spec, url) = (client(), Spec::load(), server.url.as_str());
    let session = open_session(&client, url, &inline_session(&dataset));
    let all = |step: usize| frame_images(&dataset, dataset.frames[step].frame);

    let (status, answer) = post(&client, url, &session, 0, None, &all(0));
    spec.check_json("POST", FRAMES_PATH, status, &answer);
    assert_eq!((status, cameras_used(&answer)), (200, vec!["C1", "C5"]));
    for (step, kept) in [(1, "C1"), (2, "C5")] {
        let parts: Vec<_> = all(step).into_iter().filter(|p| p.0 == kept).collect();
        let (status, answer) = post(&client, url, &session, step, None, &parts);
        spec.check_json("POST", FRAMES_PATH, status, &answer);
        assert_eq!(
            (status, cameras_used(&answer)),
            (200, vec![kept]),
            "{answer}"
        );
        for track in answer["tracks"].as_array().unwrap() {
            let boxes = track["boxes"].as_array().unwrap();
            assert_eq!(
                boxes.len(),
                2,
                "boxes in every camera, sent or not: {track}"
            );
        }
    }
    let (status, answer) = post(&client, url, &session, 3, None, &[]);
    spec.check_json("POST", FRAMES_PATH, status, &answer);
    assert_eq!(status, 422);
    assert_eq!(error_of(&answer).0, "missing_camera");

    let (status, info) = get_json(&client, &format!("{url}/v1/sessions/{session}"));
    spec.check_json("GET", "/v1/sessions/{id}", status, &info);
    assert_eq!(
        (
            info["frames_processed"].as_u64(),
            info["missing_camera_frames"].as_u64()
        ),
        (Some(3), Some(2))
    );
    let metrics = metrics_text(&client, url);
    assert!(
        metrics
            .lines()
            .any(|l| l == "mcmot_missing_camera_frames_total 2"),
        "{metrics}"
    );
}

#[test]
fn timestamps_must_keep_increasing_once_sent_and_the_rule_survives_a_restart() {
    let fixture = Fixture::new();
    let dataset = fixture.dataset();
    let state_dir = fixture.dir.path().join("state");
    let settings = [("state_dir", state_dir.to_str().unwrap())];
    let (client, spec) = (client(), Spec::load());
    let images = |step: usize| frame_images(&dataset, dataset.frames[step].frame);
    let first = fixture.serve(&settings);
    let url = first.url.as_str();
    let session = open_session(&client, url, &inline_session(&dataset));

    // Timestamps may start late; from then on each timestep needs one, increasing.
    assert_eq!(post(&client, url, &session, 0, None, &images(0)).0, 200);
    let (status, answer) = post(&client, url, &session, 1, Some("10.0"), &images(1));
    assert_eq!((status, answer["timestamp"].as_f64()), (200, Some(10.0)));
    for (timestamp, expected) in [
        (Some("10.0"), (409, "timestamp_not_increasing")),
        (Some("9.5"), (409, "timestamp_not_increasing")),
        (None, (422, "missing_field")),
    ] {
        let (status, answer) = post(&client, url, &session, 2, timestamp, &images(2));
        spec.check_json("POST", FRAMES_PATH, status, &answer);
        let (code, field) = error_of(&answer);
        assert_eq!((status, code.as_str()), expected, "{answer}");
        assert_eq!(field.as_deref(), Some("timestamp"));
    }
    // A refused timestep changes nothing: the next one is still timestep 2.
    assert_eq!(
        post(&client, url, &session, 2, Some("11.5"), &images(2)).0,
        200
    );
    let (_, info) = get_json(&client, &format!("{url}/v1/sessions/{session}"));
    assert_eq!(
        (
            info["last_timestep"].as_u64(),
            info["last_timestamp"].as_f64()
        ),
        (Some(2), Some(11.5))
    );
    drop(first); // SIGKILL: the state_dir holds the last timestamp.

    let second = fixture.serve(&settings);
    let url = second.url.as_str();
    let (status, answer) = post(&client, url, &session, 3, Some("11.0"), &images(3));
    assert_eq!(
        (status, error_of(&answer).0.as_str()),
        (409, "timestamp_not_increasing")
    );
    assert_eq!(
        post(&client, url, &session, 3, Some("12.0"), &images(3)).0,
        200
    );
}
