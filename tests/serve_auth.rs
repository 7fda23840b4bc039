//! Bearer tokens (`auth_tokens`) on the real binary: every `/v1` operation of api/openapi.yaml
//! refuses a request without a token or with a wrong one (401, WWW-Authenticate), a session is
//! reachable only with the token that opened it (404 for any other, and lists show only the
//! caller's own), and the operational routes stay open.
mod serve_support;

use reqwest::blocking::{Client, RequestBuilder, Response};
use reqwest::Method;
use serde_json::Value;
use serve_support::spec::Spec;
use serve_support::*;

const TOKEN_A: &str = "token-a-3f9c1e";
const TOKEN_B: &str = "token-b-77d02a";

/// Every operation of the spec: (method, path template).
fn operations() -> Vec<(String, String)> {
    let document: Value = serde_yaml::from_str(&Spec::yaml_text()).unwrap();
    let mut all = Vec::new();
    for (path, operations) in document["paths"].as_object().unwrap() {
        for method in operations.as_object().unwrap().keys() {
            if method != "parameters" {
                all.push((method.to_uppercase(), path.clone()));
            }
        }
    }
    all
}

fn request(client: &Client, method: &str, url: &str) -> RequestBuilder {
    let method = Method::from_bytes(method.as_bytes()).unwrap();
    let builder = client.request(method.clone(), url);
    // A small body for those that take one; a refusal comes before it is looked at.
    if method == Method::POST {
        builder
            .header("content-type", "application/json")
            .body("{}")
    } else {
        builder
    }
}

fn with_token(builder: RequestBuilder, token: &str) -> RequestBuilder {
    builder.header("authorization", format!("Bearer {token}"))
}

fn json_of(response: Response) -> (u16, Option<String>, Value) {
    let status = response.status().as_u16();
    let challenge = response
        .headers()
        .get("www-authenticate")
        .map(|v| v.to_str().unwrap().to_owned());
    (status, challenge, response.json().unwrap())
}

fn open_session_as(client: &Client, url: &str, token: &str, body: &Value) -> String {
    let response = with_token(client.post(format!("{url}/v1/sessions")), token)
        .json(body)
        .send()
        .unwrap();
    assert_eq!(response.status(), 201);
    let info: Value = response.json().unwrap();
    info["session_id"].as_str().unwrap().to_owned()
}

fn session_ids(client: &Client, url: &str, token: &str) -> Vec<String> {
    let response = with_token(client.get(format!("{url}/v1/sessions")), token)
        .send()
        .unwrap();
    assert_eq!(response.status(), 200);
    let list: Value = response.json().unwrap();
    list["sessions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["session_id"].as_str().unwrap().to_owned())
        .collect()
}

#[test]
fn every_v1_operation_needs_a_valid_token_and_sessions_belong_to_their_token() {
    let fixture = Fixture::new();
    let dataset = fixture.dataset();
    let tokens = format!("{TOKEN_A}, {TOKEN_B}");
    let server = fixture.serve(&[("auth_tokens", &tokens)]);
    let spec = Spec::load();
    let client = client();
    let url = server.url.as_str();
    let session = open_session_as(&client, url, TOKEN_A, &inline_session(&dataset));
    let frame = form("0", &frame_images(&dataset, 0));
    let response = with_token(
        client.post(format!("{url}/v1/sessions/{session}/frames")),
        TOKEN_A,
    )
    .multipart(frame)
    .send()
    .unwrap();
    assert_eq!(response.status(), 200);

    let v1: Vec<_> = operations()
        .into_iter()
        .filter(|(_, path)| path.starts_with("/v1/"))
        .collect();
    assert!(v1.len() >= 7, "{v1:?}");
    for (method, template) in &v1 {
        let target = format!("{url}{}", template.replace("{id}", &session));
        for (presented, error) in [
            (None, None),
            (Some(format!("Bearer {TOKEN_A}x")), Some("invalid_token")),
            (Some(format!("Basic {TOKEN_A}")), None),
            (Some(TOKEN_A.to_owned()), None),
        ] {
            let mut builder = request(&client, method, &target);
            if let Some(value) = &presented {
                builder = builder.header("authorization", value);
            }
            let (status, challenge, body) = json_of(builder.send().unwrap());
            assert_eq!(
                status, 401,
                "{method} {template} with {presented:?}: {body}"
            );
            spec.check_json(method, template, status, &body);
            assert_eq!(
                error_of(&body),
                ("unauthorized".into(), Some("authorization".into()))
            );
            let challenge =
                challenge.unwrap_or_else(|| panic!("{method} {template}: no challenge"));
            assert!(
                challenge.starts_with("Bearer realm=\"mcmot\""),
                "{challenge}"
            );
            assert_eq!(
                challenge.contains("invalid_token"),
                error.is_some(),
                "{challenge}"
            );
            assert!(
                !body.to_string().contains(TOKEN_A),
                "the answer echoes no token"
            );
        }
    }

    // Token B cannot reach, change or see token A's session: 404, as for no session at all.
    for (method, template) in v1.iter().filter(|(_, path)| path.contains("{id}")) {
        let target = format!("{url}{}", template.replace("{id}", &session));
        let response = with_token(request(&client, method, &target), TOKEN_B)
            .send()
            .unwrap();
        let (status, _, body) = json_of(response);
        assert_eq!(status, 404, "{method} {template} with token B: {body}");
        spec.check_json(method, template, status, &body);
        assert_eq!(error_of(&body).0, "session_not_found");
    }
    assert_eq!(
        session_ids(&client, url, TOKEN_A),
        std::slice::from_ref(&session)
    );
    assert!(session_ids(&client, url, TOKEN_B).is_empty());
    let theirs = open_session_as(&client, url, TOKEN_B, &inline_session(&dataset));
    assert_eq!(session_ids(&client, url, TOKEN_B), [theirs]);
    assert_eq!(
        session_ids(&client, url, TOKEN_A),
        std::slice::from_ref(&session)
    );

    // Token A's session is as it was, and token A still has it all.
    let response = with_token(client.get(format!("{url}/v1/sessions/{session}")), TOKEN_A)
        .send()
        .unwrap();
    let (status, _, info) = json_of(response);
    assert_eq!((status, info["last_timestep"].as_i64()), (200, Some(0)));
    let response = with_token(
        client.delete(format!("{url}/v1/sessions/{session}")),
        TOKEN_A,
    )
    .send()
    .unwrap();
    assert_eq!(response.status(), 204);

    // The operational routes stay open: no token, no 401.
    for (method, template) in operations()
        .iter()
        .filter(|(method, path)| !path.starts_with("/v1/") && method == "GET")
    {
        let response = client.get(format!("{url}{template}")).send().unwrap();
        assert_eq!(
            response.status(),
            200,
            "{method} {template} without a token"
        );
    }
}

#[test]
fn an_empty_token_in_the_list_stops_the_server_naming_the_field() {
    for tokens in ["abc,,def", "abc,"] {
        let output = std::process::Command::new(BIN)
            .args(["serve", "--config"])
            .arg(repo().join("configs/serve.toml"))
            .args(["--listen", "127.0.0.1:0"])
            .env("MCMOT_SERVE_AUTH_TOKENS", tokens)
            .output()
            .unwrap();
        assert!(!output.status.success(), "{tokens:?} started a server");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(stderr.contains("auth_tokens"), "{tokens:?}: {stderr}");
        assert!(stderr.contains("empty"), "{tokens:?}: {stderr}");
    }
}

#[test]
fn replay_sends_its_token_and_without_one_says_the_server_wants_it() {
    let fixture = Fixture::new();
    let server = fixture.serve(&[("auth_tokens", TOKEN_A)]);
    let replay = |token: Option<&str>, out: &str| {
        let mut command = std::process::Command::new(BIN);
        command
            .args(["replay", "--server", &server.url, "--data"])
            .arg(&fixture.data)
            .args(["--split", "all", "--out"])
            .arg(fixture.dir.path().join(out))
            .env("MCMOT_THREADS", "1")
            .env_remove("MCMOT_TOKEN");
        if let Some(token) = token {
            command.env("MCMOT_TOKEN", token);
        }
        command.output().unwrap()
    };
    let refused = replay(None, "refused");
    assert!(!refused.status.success());
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        stderr.contains("401") && stderr.contains("authorization"),
        "{stderr}"
    );
    let answered = replay(Some(TOKEN_A), "answered");
    assert!(
        answered.status.success(),
        "{}",
        String::from_utf8_lossy(&answered.stderr)
    );
    assert!(
        fixture
            .dir
            .path()
            .join("answered")
            .read_dir()
            .unwrap()
            .count()
            > 0
    );
    // The token never shows in what replay prints.
    let printed = String::from_utf8_lossy(&answered.stdout);
    assert!(!printed.contains(TOKEN_A), "{printed}");
}
