//! Echo and amplification on the real binary: an error repeats at most a short piece of what
//! the client sent (`…(truncated)`), so no answer is much larger than its request, however
//! large a bogus value, field name, part name or timestep is (JSON escapes included).
mod serve_support;

use reqwest::blocking::{multipart, Client};
use serde_json::Value;
use serve_support::*;

const HUGE: usize = 2 * 1024 * 1024;
/// An error answer stays well under this, whatever its request was.
const MAX_ANSWER: usize = 8 * 1024;

/// The status and raw body of a JSON `POST /v1/sessions` whose body is `body`.
fn post_json(client: &Client, url: &str, body: String) -> (u16, Vec<u8>) {
    let response = client
        .post(format!("{url}/v1/sessions"))
        .header("content-type", "application/json")
        .body(body)
        .send()
        .unwrap();
    (
        response.status().as_u16(),
        response.bytes().unwrap().to_vec(),
    )
}

fn post_form(client: &Client, url: &str, session: &str, form: multipart::Form) -> (u16, Vec<u8>) {
    let response = post_frame(client, url, session, form);
    (
        response.status().as_u16(),
        response.bytes().unwrap().to_vec(),
    )
}

/// A short error: its code, and the message says what was cut.
fn assert_short(what: &str, request_len: usize, (status, body): (u16, Vec<u8>), code: &str) {
    assert!(
        body.len() < MAX_ANSWER && body.len() < request_len + 1024 * 1024,
        "{what}: a {} byte answer to a {request_len} byte request",
        body.len()
    );
    let body: Value = serde_json::from_slice(&body).unwrap();
    assert!((400..500).contains(&status), "{what}: {status} {body}");
    assert_eq!(error_of(&body).0, code, "{what}: {body}");
    let message = body["error"]["message"].as_str().unwrap();
    let field = body["error"]["field"].as_str().unwrap_or_default();
    assert!(
        message.contains("(truncated)") || field.contains("(truncated)"),
        "{what}: says it cut the echo: {body}"
    );
}

#[test]
fn no_error_echoes_a_large_request_back() {
    let fixture = Fixture::new();
    let server = fixture.serve(&[]);
    let url = server.url.as_str();
    let client = client();
    let long = "x".repeat(HUGE);
    // Six bytes each in a JSON answer too: an echo would be as large as the request.
    let escaped = "\\u0001".repeat(HUGE);
    for (what, body, code) in [
        (
            "a 2 MiB field name",
            format!("{{\"{long}\": 1}}"),
            "invalid_field",
        ),
        (
            "a 2 MiB value",
            format!("{{\"cameras\": \"{long}\"}}"),
            "invalid_field",
        ),
        (
            "a 2 MiB value of control characters",
            format!("{{\"cameras\": \"{escaped}\"}}"),
            "invalid_field",
        ),
        (
            "a 50 MB scene name",
            format!("{{\"scene\": \"{}\"}}", "s".repeat(50_000_000)),
            "unknown_scene",
        ),
    ] {
        let len = body.len();
        assert_short(what, len, post_json(&client, url, body), code);
    }

    let session = open_session(&client, url, &inline_session(&fixture.dataset()));
    let image = frame_images(&fixture.dataset(), 0).remove(0).1;
    let named = multipart::Form::new().text("timestep", "0").part(
        long.clone(),
        multipart::Part::bytes(image).file_name("a.png"),
    );
    assert_short(
        "a 2 MiB part name",
        HUGE,
        post_form(&client, url, &session, named),
        "unknown_camera",
    );
    let form = form(&long, &frame_images(&fixture.dataset(), 0));
    assert_short(
        "a 2 MiB timestep",
        HUGE,
        post_form(&client, url, &session, form),
        "invalid_field",
    );
}
