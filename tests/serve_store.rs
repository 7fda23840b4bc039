//! Two servers sharing a `state_store` (a Redis of the test's own, on a free loopback port):
//! either one answers any session, with the tracks of one uninterrupted server; a stale copy
//! never answers; a timestep committed and asked again is answered again; a store that does
//! not answer is a 503 that changes nothing; ids are scoped by token on every replica; a
//! delete on one replica is seen by the other.
mod serve_support;

use reqwest::blocking::Client;
use serde_json::{json, Value};
use serve_support::*;
use std::net::TcpListener;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const STEPS: usize = 8;

/// A `redis-server` on a free port, killed when dropped.
struct Redis {
    child: Child,
    url: String,
}

impl Redis {
    fn start() -> Self {
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let child = Command::new("redis-server")
            .args(["--port", &port.to_string(), "--bind", "127.0.0.1"])
            .args(["--save", "", "--appendonly", "no"])
            .stdout(Stdio::null())
            .spawn()
            .expect("redis-server is installed (`make test` installs Debian's redis-server)");
        let start = Instant::now();
        while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(
                start.elapsed() < Duration::from_secs(20),
                "redis did not start"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        Self {
            child,
            url: format!("redis://127.0.0.1:{port}/"),
        }
    }

    fn signal(&self, name: &str) {
        let status = Command::new("kill")
            .args([&format!("-{name}"), &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
    }
}

impl Drop for Redis {
    fn drop(&mut self) {
        self.signal("CONT");
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn post(client: &Client, url: &str, session: &str, fixture: &Fixture, step: usize) -> Value {
    let (status, answer) = post_status(client, url, session, fixture, step);
    assert_eq!(status, 200, "{answer}");
    answer
}

fn post_status(
    client: &Client,
    url: &str,
    session: &str,
    fixture: &Fixture,
    step: usize,
) -> (u16, Value) {
    let dataset = fixture.dataset();
    let frame = dataset.frames[step].frame;
    let response = post_frame(
        client,
        url,
        session,
        form(&frame.to_string(), &frame_images(&dataset, frame)),
    );
    (response.status().as_u16(), response.json().unwrap())
}

fn tracks(answer: &Value) -> Value {
    json!({ "timestep": answer["timestep"], "tracks": answer["tracks"] })
}

fn store_loads(client: &Client, url: &str) -> u64 {
    metrics_text(client, url)
        .lines()
        .find_map(|l| l.strip_prefix("mcmot_state_store_loads_total "))
        .unwrap()
        .trim()
        .parse()
        .unwrap()
}

#[test]
fn replicas_sharing_a_store_answer_any_session_from_its_newest_state() {
    let fixture = Fixture::new();
    let client = client();
    let expected: Vec<Value> = {
        let server = fixture.serve(&[]);
        let session = open_session(&client, &server.url, &inline_session(&fixture.dataset()));
        (0..STEPS)
            .map(|step| tracks(&post(&client, &server.url, &session, &fixture, step)))
            .collect()
    };
    let redis = Redis::start();
    let store = [("state_store", redis.url.as_str())];
    let (a, b) = (fixture.serve(&store), fixture.serve(&store));
    let mut body = inline_session(&fixture.dataset());
    body["session_id"] = json!("rig-1");
    assert_eq!(open_session(&client, &a.url, &body), "rig-1");
    // The id is taken on every replica, not only on the one that opened it.
    let response = client
        .post(format!("{}/v1/sessions", b.url))
        .json(&body)
        .send()
        .unwrap();
    assert_eq!(response.status(), 409);
    // Steps alternate between the replicas: each one's copy is stale at every other step.
    let mut got = Vec::new();
    for step in 0..STEPS {
        let url = if step % 3 == 0 { &a.url } else { &b.url };
        got.push(tracks(&post(&client, url, "rig-1", &fixture, step)));
    }
    assert_eq!(got, expected);
    assert!(store_loads(&client, &a.url) >= 2 && store_loads(&client, &b.url) >= 1);
    // A committed timestep asked again (its answer lost with a replica) is answered again,
    // on either replica; another request for that timestep is still refused.
    let again = post(&client, &a.url, "rig-1", &fixture, STEPS - 1);
    assert_eq!(tracks(&again), expected[STEPS - 1]);
    let dataset = fixture.dataset();
    let last = dataset.frames[STEPS - 1].frame;
    let mut other = frame_images(&dataset, dataset.frames[0].frame);
    other.truncate(1);
    let response = post_frame(&client, &b.url, "rig-1", form(&last.to_string(), &other));
    assert_eq!(response.status(), 409);
    // Deleted on one replica, gone on the other, whose copy is not used again.
    let deleted = client
        .delete(format!("{}/v1/sessions/rig-1", b.url))
        .send()
        .unwrap();
    assert_eq!(deleted.status(), 204);
    let (status, body) = get_json(&client, &format!("{}/v1/sessions/rig-1", a.url));
    assert_eq!(
        (status, error_of(&body).0.as_str()),
        (404, "session_not_found")
    );
}

#[test]
fn a_store_that_does_not_answer_is_a_503_that_changes_nothing() {
    let fixture = Fixture::new();
    let client = client();
    let redis = Redis::start();
    let server = fixture.serve(&[
        ("state_store", redis.url.as_str()),
        ("state_store_timeout_ms", "300"),
    ]);
    let session = open_session(&client, &server.url, &inline_session(&fixture.dataset()));
    let first = post(&client, &server.url, &session, &fixture, 0);
    redis.signal("STOP");
    let start = Instant::now();
    let (status, body) = post_status(&client, &server.url, &session, &fixture, 1);
    assert_eq!(status, 503, "{body}");
    assert_eq!(error_of(&body).0, "store_unavailable");
    assert!(start.elapsed() < Duration::from_secs(5));
    redis.signal("CONT");
    let (status, info) = get_json(&client, &format!("{}/v1/sessions/{session}", server.url));
    assert_eq!(status, 200, "{info}");
    assert_eq!(info["last_timestep"], first["timestep"]);
    post(&client, &server.url, &session, &fixture, 1);
    let (_, health) = get_json(&client, &format!("{}/healthz", server.url));
    assert_eq!(health["status"], "ok");
}

#[test]
fn two_tokens_may_use_one_id_without_either_learning_of_the_other() {
    let fixture = Fixture::new();
    let client = client();
    let redis = Redis::start();
    let settings = [
        ("state_store", redis.url.as_str()),
        ("auth_tokens", "token-a,token-b"),
    ];
    let (a, b) = (fixture.serve(&settings), fixture.serve(&settings));
    let open = |url: &str, token: &str| {
        client
            .post(format!("{url}/v1/sessions"))
            .bearer_auth(token)
            .header("x-mcmot-session-id", "shared")
            .json(&inline_session(&fixture.dataset()))
            .send()
            .unwrap()
            .status()
            .as_u16()
    };
    assert_eq!(open(&a.url, "token-a"), 201);
    assert_eq!(open(&b.url, "token-b"), 201);
    assert_eq!(open(&b.url, "token-a"), 409);
    for (url, token) in [(&a.url, "token-b"), (&b.url, "token-a")] {
        let response = client
            .delete(format!("{url}/v1/sessions/shared"))
            .bearer_auth(token)
            .send()
            .unwrap();
        assert_eq!(response.status(), 204);
    }
    for url in [&a.url, &b.url] {
        for token in ["token-a", "token-b"] {
            let response = client
                .get(format!("{url}/v1/sessions/shared"))
                .bearer_auth(token)
                .send()
                .unwrap();
            assert_eq!(response.status(), 404);
        }
    }
}
