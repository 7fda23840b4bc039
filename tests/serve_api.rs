//! The service end to end on the real binary: one session life cycle over every endpoint and
//! every timestep of a synthetic dataset, each answer checked against api/openapi.yaml.
mod serve_support;

use serde_json::Value;
use serve_support::spec::Spec;
use serve_support::*;
use std::collections::BTreeSet;
use std::time::{Duration, Instant};

#[test]
fn a_session_lives_through_every_endpoint_and_every_answer_matches_the_spec() {
    let fixture = Fixture::new();
    let dataset = fixture.dataset();
    let server = fixture.serve(&[]);
    let spec = Spec::load();
    let client = client();
    let url = server.url.as_str();

    let (status, health) = get_json(&client, &format!("{url}/healthz"));
    spec.check_json("GET", "/healthz", status, &health);
    assert_eq!((status, health["status"].as_str()), (200, Some("ok")));
    let (status, ready) = get_json(&client, &format!("{url}/readyz"));
    spec.check_json("GET", "/readyz", status, &ready);
    assert_eq!((status, ready["model"].as_str()), (200, Some("tiny-bev")));

    let response = client.get(format!("{url}/openapi.yaml")).send().unwrap();
    assert_eq!(response.status(), 200);
    assert_eq!(content_type(&response), "application/yaml");
    spec.check_status("GET", "/openapi.yaml", 200, Some("application/yaml"));
    assert_eq!(
        response.text().unwrap(),
        Spec::yaml_text(),
        "the server serves its own contract"
    );
    let response = client.get(format!("{url}/viewer")).send().unwrap();
    assert_eq!(response.status(), 200);
    assert_eq!(content_type(&response), "text/html; charset=utf-8");
    spec.check_status("GET", "/viewer", 200, Some("text/html"));

    let (status, scenes) = get_json(&client, &format!("{url}/v1/scenes"));
    spec.check_json("GET", "/v1/scenes", status, &scenes);
    let names: Vec<&str> = scenes["scenes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["synth-duo"]);

    let (status, sessions) = get_json(&client, &format!("{url}/v1/sessions"));
    spec.check_json("GET", "/v1/sessions", status, &sessions);
    assert!(sessions["sessions"].as_array().unwrap().is_empty());

    // The same cameras twice: inline, and through the configured scene.
    let mut ids = Vec::new();
    for body in [
        inline_session(&dataset),
        serde_json::json!({ "scene": "synth-duo" }),
    ] {
        let response = client
            .post(format!("{url}/v1/sessions"))
            .json(&body)
            .send()
            .unwrap();
        let status = response.status().as_u16();
        let info: Value = response.json().unwrap();
        spec.check_json("POST", "/v1/sessions", status, &info);
        assert_eq!(status, 201, "{info}");
        let cameras: Vec<(&str, u64, u64)> = info["cameras"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| {
                (
                    c["id"].as_str().unwrap(),
                    c["width"].as_u64().unwrap(),
                    c["height"].as_u64().unwrap(),
                )
            })
            .collect();
        assert_eq!(cameras, [("C1", 96, 64), ("C5", 96, 64)]);
        assert!(info["last_timestep"].is_null());
        ids.push(info["session_id"].as_str().unwrap().to_owned());
    }
    assert_ne!(ids[0], ids[1]);
    let (status, sessions) = get_json(&client, &format!("{url}/v1/sessions"));
    spec.check_json("GET", "/v1/sessions", status, &sessions);
    assert_eq!(sessions["sessions"].as_array().unwrap().len(), 2);

    let mut seen_ids = BTreeSet::new();
    let mut saw_inactive = false;
    for frame in &dataset.frames {
        let images = frame_images(&dataset, frame.frame);
        let mut answers = Vec::new();
        for id in &ids {
            let response = post_frame(&client, url, id, form(&frame.frame.to_string(), &images));
            let status = response.status().as_u16();
            let answer: Value = response.json().unwrap();
            spec.check_json("POST", "/v1/sessions/{id}/frames", status, &answer);
            assert_eq!(status, 200, "{answer}");
            assert_eq!(answer["timestep"].as_u64(), Some(frame.frame as u64));

            let (status, state) = get_json(&client, &format!("{url}/v1/sessions/{id}/tracks"));
            spec.check_json("GET", "/v1/sessions/{id}/tracks", status, &state);
            assert_eq!(
                state["tracks"], answer["tracks"],
                "GET /tracks is the last answer"
            );
            assert_eq!(state["timestep"], answer["timestep"]);
            answers.push(answer);
        }
        assert_eq!(
            answers[0]["tracks"], answers[1]["tracks"],
            "inline and scene sessions agree"
        );
        for track in answers[0]["tracks"].as_array().unwrap() {
            seen_ids.insert(track["track_id"].as_u64().unwrap());
            saw_inactive |= track["status"] == "inactive";
            let cameras: Vec<&str> = track["boxes"]
                .as_array()
                .unwrap()
                .iter()
                .map(|b| b["camera"].as_str().unwrap())
                .collect();
            assert_eq!(cameras, ["C1", "C5"]);
        }
    }
    assert!(dataset.frames.len() >= 20);
    assert!(
        !seen_ids.is_empty(),
        "the tiny model at threshold {THRESHOLD} starts tracks"
    );
    assert!(
        saw_inactive,
        "some track went inactive and was reported as such"
    );

    let (status, info) = get_json(&client, &format!("{url}/v1/sessions/{}", ids[0]));
    spec.check_json("GET", "/v1/sessions/{id}", status, &info);
    assert_eq!(
        info["frames_processed"].as_u64(),
        Some(dataset.frames.len() as u64)
    );
    assert_eq!(
        info["last_timestep"].as_u64(),
        Some(dataset.frames.last().unwrap().frame as u64)
    );

    let metrics = client.get(format!("{url}/metrics")).send().unwrap();
    assert_eq!(metrics.status(), 200);
    assert!(content_type(&metrics).starts_with("text/plain"));
    spec.check_status("GET", "/metrics", 200, Some("text/plain"));
    let metrics = metrics.text().unwrap();
    let steps = 2 * dataset.frames.len();
    for expected in [
        format!("mcmot_model_step_duration_seconds_count {steps}"),
        format!("mcmot_decode_duration_seconds_count {steps}"),
        "mcmot_active_sessions 2".to_owned(),
        "mcmot_queue_depth 0".to_owned(),
        "mcmot_active_tracks ".to_owned(),
        format!(
            "mcmot_http_request_duration_seconds_count{{method=\"POST\",route=\"/v1/sessions/{{id}}/frames\",status=\"200\"}} {steps}"
        ),
    ] {
        assert!(metrics.contains(&expected), "/metrics lacks `{expected}`:\n{metrics}");
    }

    let response = client
        .delete(format!("{url}/v1/sessions/{}", ids[0]))
        .send()
        .unwrap();
    assert_eq!(response.status(), 204);
    spec.check_status("DELETE", "/v1/sessions/{id}", 204, None);
    for (method, path) in [
        ("GET", "/v1/sessions/{id}"),
        ("DELETE", "/v1/sessions/{id}"),
        ("GET", "/v1/sessions/{id}/tracks"),
        ("GET", "/v1/sessions/{id}/events"),
    ] {
        let full = format!("{url}{}", path.replace("{id}", &ids[0]));
        let response = client
            .request(method.parse().unwrap(), full)
            .send()
            .unwrap();
        let status = response.status().as_u16();
        let body: Value = response.json().unwrap();
        spec.check_json(method, path, status, &body);
        assert_eq!(
            (status, error_of(&body).0.as_str()),
            (404, "session_not_found")
        );
    }
    let (status, sessions) = get_json(&client, &format!("{url}/v1/sessions"));
    assert_eq!(
        (status, sessions["sessions"].as_array().unwrap().len()),
        (200, 1)
    );

    // A snapshot restores on another server (tests/serve_durable.rs); here its session is open.
    let snapshot = client
        .get(format!("{url}/v1/sessions/{}/snapshot", ids[1]))
        .send()
        .unwrap();
    assert_eq!(snapshot.status(), 200);
    assert_eq!(content_type(&snapshot), "application/octet-stream");
    spec.check_status(
        "GET",
        "/v1/sessions/{id}/snapshot",
        200,
        Some("application/octet-stream"),
    );
    let response = client
        .post(format!("{url}/v1/sessions/restore"))
        .header("content-type", "application/octet-stream")
        .body(snapshot.bytes().unwrap())
        .send()
        .unwrap();
    let status = response.status().as_u16();
    let body: Value = response.json().unwrap();
    spec.check_json("POST", "/v1/sessions/restore", status, &body);
    assert_eq!(
        (status, error_of(&body).0.as_str()),
        (409, "session_exists")
    );

    let (status, body) = get_json(&client, &format!("{url}/v2/nothing"));
    assert_eq!((status, error_of(&body).0.as_str()), (404, "not_found"));
    let response = client.put(format!("{url}/v1/sessions")).send().unwrap();
    let status = response.status().as_u16();
    assert_eq!(
        (status, error_of(&response.json().unwrap()).0.as_str()),
        (405, "method_not_allowed")
    );

    let metrics = metrics_text(&client, url);
    assert!(
        metrics.contains("mcmot_rejected_requests_total{reason=\"session_not_found\"} 4"),
        "{metrics}"
    );
    assert!(metrics.contains("mcmot_active_sessions 1"), "{metrics}");
    assert!(
        spec.unchecked_operations().is_empty(),
        "operations of api/openapi.yaml no answer was checked for: {:?}",
        spec.unchecked_operations()
    );
}

fn content_type(response: &reqwest::blocking::Response) -> String {
    response.headers()["content-type"]
        .to_str()
        .unwrap()
        .to_owned()
}

#[test]
fn idle_sessions_expire() {
    let fixture = Fixture::new();
    let server = fixture.serve(&[("session_idle_timeout_s", "1")]);
    let client = client();
    let id = open_session(&client, &server.url, &inline_session(&fixture.dataset()));
    let deadline = Instant::now() + Duration::from_secs(30);
    let status = loop {
        // Listing does not count as using a session; reading it would.
        let (_, list) = get_json(&client, &format!("{}/v1/sessions", server.url));
        if list["sessions"].as_array().unwrap().is_empty() || Instant::now() > deadline {
            break get_json(&client, &format!("{}/v1/sessions/{id}", server.url)).0;
        }
        std::thread::sleep(Duration::from_millis(700));
    };
    assert_eq!(status, 404, "an idle session is closed");
}

#[test]
fn the_spec_check_catches_a_wrong_answer() {
    let spec = Spec::load();
    let wrong = [
        serde_json::json!({ "status": "ok", "extra": 1 }),
        serde_json::json!({ "error": { "code": "x", "message": "m" } }),
    ];
    for (body, (method, path, status)) in wrong
        .iter()
        .zip([("GET", "/healthz", 200), ("GET", "/v1/sessions/{id}", 404)])
    {
        let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            spec.check_json(method, path, status, body)
        }));
        assert!(
            caught.is_err(),
            "{body} passed the check of {method} {path}"
        );
    }
    let undocumented = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        spec.check_status("GET", "/healthz", 500, None)
    }));
    assert!(undocumented.is_err(), "an undocumented status passes");
}

/// A noise PNG compresses badly: a few MB, past axum's 2 MB default for multipart.
fn noise_png(width: u32, height: u32) -> Vec<u8> {
    let mut state = 12345u32;
    let image = image::RgbImage::from_fn(width, height, |_, _| {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        let [a, b, c, _] = state.to_le_bytes();
        image::Rgb([a, b, c])
    });
    let mut bytes = Vec::new();
    image
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
    bytes
}

#[test]
fn the_resize_policy_takes_large_images_of_any_size() {
    let fixture = Fixture::new();
    let dataset = fixture.dataset();
    let server = fixture.serve(&[("image_size_policy", "resize")]);
    let client = client();
    let id = open_session(&client, &server.url, &inline_session(&dataset));
    let mut images = frame_images(&dataset, dataset.frames[0].frame);
    images[0].1 = noise_png(1200, 900);
    assert!(images[0].1.len() > 3 << 20, "the body must exceed 2 MB");
    let response = post_frame(&client, &server.url, &id, form("0", &images));
    let status = response.status().as_u16();
    let answer: Value = response.json().unwrap();
    Spec::load().check_json("POST", "/v1/sessions/{id}/frames", status, &answer);
    assert_eq!(status, 200, "{answer}");
}
