//! The scaled-out service on the real binaries (scripts/cluster.sh: Redis, 3 `mcmot serve`
//! replicas sharing it as their session store, HAProxy with deploy/haproxy.cfg hashing on the
//! session id): the cluster starts and stops cleanly; sessions opened through the proxy, with
//! or without an id of their own, are answered from their first timestep; and sessions keep
//! the tracks of an uninterrupted single server while a replica is killed, while every replica
//! is restarted in turn, and while Redis is paused.
mod cluster_support;
mod serve_support;

use cluster_support::*;
use serde_json::{json, Value};
use serve_support::{client, get_json, inline_session, Fixture};
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Barrier, Mutex};

/// Each cluster loads the model three times: one at a time keeps a small machine responsive.
static ONE_CLUSTER_AT_A_TIME: Mutex<()> = Mutex::new(());
/// Sessions streamed at once in the failover and restart tests.
const SESSIONS: usize = 6;
/// Retries a session may need when its replica goes (its answer lost, or none ready yet).
const MAX_RETRIES: u32 = 2;

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_CLUSTER_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// `POST /v1/sessions` through the proxy: status and body.
fn create(proxy: &str, body: &Value, header: Option<&str>) -> (u16, Value) {
    let mut request = client().post(format!("{proxy}/v1/sessions")).json(body);
    if let Some(id) = header {
        request = request.header("x-mcmot-session-id", id);
    }
    let response = request.send().unwrap();
    let status = response.status().as_u16();
    (status, response.json().unwrap())
}

fn open(proxy: &str, body: &Value) -> String {
    let (status, info) = create(proxy, body, None);
    assert_eq!(status, 201, "{info}");
    info["session_id"].as_str().unwrap().to_owned()
}

#[test]
fn up_prints_each_process_the_proxy_forwards_and_down_stops_them_all() {
    let _one = one_at_a_time();
    let fixture = Fixture::new();
    let mut cluster = Cluster::up(&fixture, 3, &[]);
    let lines: Vec<&str> = cluster.lines.lines().collect();
    assert_eq!(lines.len(), 5, "{}", cluster.lines);
    assert!(lines[0].starts_with("proxy http://127.0.0.1:"));
    for (i, line) in lines[1..4].iter().enumerate() {
        assert!(line.starts_with(&format!("replica {} ", i + 1)), "{line}");
    }
    assert!(lines[4].starts_with("redis "), "{}", lines[4]);
    assert_eq!(
        cluster.status(),
        cluster.lines,
        "status prints the same lines"
    );
    for pid in cluster.pids() {
        assert!(alive(pid), "{pid} of\n{}", cluster.lines);
    }

    let client = client();
    for replica in &cluster.replicas {
        let (status, _) = get_json(&client, &format!("{}/readyz", replica.url));
        assert_eq!(status, 200, "{}", replica.url);
    }
    let (status, health) = get_json(&client, &format!("{}/healthz", cluster.proxy));
    assert_eq!(status, 200, "{health}");
    let own = client
        .get(format!("{}/proxy/healthz", cluster.proxy))
        .send()
        .unwrap();
    assert_eq!(own.status(), 200);

    // The config the proxy runs (deploy/haproxy.cfg and one server line per replica) is one
    // HAProxy accepts.
    let config = cluster.dir.path().join("haproxy.cfg");
    let check = Command::new("haproxy")
        .args(["-c", "-f"])
        .arg(&config)
        // -c binds nothing: any port will do.
        .env("MCMOT_PROXY_LISTEN", "127.0.0.1:8080")
        .output()
        .expect("haproxy (make test installs it)");
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let text = std::fs::read_to_string(&config).unwrap();
    assert_eq!(text.matches("\n    server r").count(), 3, "{text}");

    let pids = cluster.pids();
    let output = cluster.down();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    for pid in pids {
        assert!(!alive(pid), "{pid} still runs after down");
    }
    assert!(
        client
            .get(format!("{}/proxy/healthz", cluster.proxy))
            .send()
            .is_err(),
        "the proxy still answers after down"
    );
    let left: Vec<String> = std::fs::read_dir(cluster.dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name.ends_with(".pid") || name.ends_with(".port"))
        .collect();
    assert!(left.is_empty(), "down left {left:?}");
}

#[test]
fn sessions_opened_through_the_proxy_with_or_without_an_id_answer_from_the_first_step() {
    let _one = one_at_a_time();
    let fixture = Fixture::new();
    let dataset = fixture.dataset();
    let cluster = Cluster::up(&fixture, 3, &[]);
    let proxy = &cluster.proxy;
    let body = inline_session(&dataset);
    let mut named = body.clone();
    named["session_id"] = json!("cam-rig-1");

    let mut sessions = Vec::new();
    // Ids the server makes: several, so they spread over the replicas.
    for _ in 0..4 {
        sessions.push(open(proxy, &body));
    }
    assert_eq!(open(proxy, &named), "cam-rig-1");
    let (status, info) = create(proxy, &body, Some("cam-rig-2"));
    assert_eq!(status, 201, "{info}");
    assert_eq!(info["session_id"], "cam-rig-2");
    sessions.extend(["cam-rig-1".to_owned(), "cam-rig-2".to_owned()]);
    // An open id is not opened twice, whichever replica the second try reaches.
    let (status, info) = create(proxy, &named, None);
    assert_eq!(status, 409, "{info}");
    let mut bad = body.clone();
    bad["session_id"] = json!("no spaces/or slashes");
    let (status, info) = create(proxy, &bad, None);
    assert_eq!(status, 422, "{info}");
    assert_eq!(info["error"]["code"], "invalid_session_id", "{info}");

    let client = client();
    let first = dataset.frames[0].frame;
    for session in &sessions {
        let mut retries = 0;
        post_step(&client, proxy, session, &dataset, first, &mut retries);
        assert_eq!(retries, 0, "{session}");
        let url = format!("{proxy}/v1/sessions/{session}");
        let (status, info) = get_json(&client, &url);
        assert_eq!(status, 200, "{info}");
        assert_eq!(info["frames_processed"], 1, "{info}");
        let (status, tracks) = get_json(&client, &format!("{url}/tracks"));
        assert_eq!(status, 200, "{tracks}");
        let deleted = client.delete(&url).send().unwrap();
        assert_eq!(deleted.status(), 204, "{session}");
    }
}

#[test]
fn the_proxy_sends_every_request_naming_one_session_to_one_replica() {
    let _one = one_at_a_time();
    let fixture = Fixture::new();
    let cluster = Cluster::up(&fixture, 3, &[]);
    let client = client();
    let proxy = &cluster.proxy;
    let mut owners = Vec::new();
    for id in ["rig-a", "rig-b", "rig-c", "rig-d", "rig-e", "rig-f"] {
        let before = cluster.requests_per_replica();
        // The answers do not matter here (the session may not exist): where they go does.
        let url = format!("{proxy}/v1/sessions/{id}");
        client.get(&url).send().unwrap();
        client.get(format!("{url}/tracks?since=0")).send().unwrap();
        client.post(format!("{url}/frames")).send().unwrap();
        client.delete(&url).send().unwrap();
        client
            .post(format!("{proxy}/v1/sessions"))
            .json(&json!({ "session_id": id }))
            .send()
            .unwrap();
        for route in ["/v1/sessions", "/v1/sessions/restore"] {
            client
                .post(format!("{proxy}{route}"))
                .header("x-mcmot-session-id", id)
                .header("content-type", "application/octet-stream")
                .body("not json")
                .send()
                .unwrap();
        }
        let after = cluster.requests_per_replica();
        let got: Vec<u64> = after.iter().zip(&before).map(|(a, b)| a - b).collect();
        let owner = got.iter().position(|&n| n > 0).unwrap();
        assert_eq!(got.iter().sum::<u64>(), 7, "{id}: {got:?}");
        assert_eq!(got[owner], 7, "{id}: one replica gets them all: {got:?}");
        owners.push(owner);
    }
    owners.sort_unstable();
    owners.dedup();
    assert!(
        owners.len() > 1,
        "six ids spread over the replicas: {owners:?}"
    );
}

/// `SESSIONS` sessions stream every frame through the proxy from threads of their own; at
/// `pause` timesteps each waits for `between` (run once, by the last to arrive) to finish.
/// Returns each session's answers and retries.
fn stream_sessions(
    proxy: &str,
    fixture: &Fixture,
    pause: usize,
    between: impl FnOnce() + Send,
) -> Vec<(Vec<Value>, u32)> {
    let dataset = fixture.dataset();
    let body = inline_session(&dataset);
    let ids: Vec<String> = (0..SESSIONS).map(|_| open(proxy, &body)).collect();
    let barrier = Barrier::new(SESSIONS);
    let between = Mutex::new(Some(between));
    std::thread::scope(|scope| {
        let handles: Vec<_> = ids
            .iter()
            .map(|id| {
                let (dataset, barrier, between) = (&dataset, &barrier, &between);
                scope.spawn(move || {
                    let client = client();
                    let mut retries = 0;
                    // A panic before the barriers is held until after them, so the other
                    // threads are not left waiting there forever.
                    let first = catch_unwind(AssertUnwindSafe(|| {
                        stream(&client, proxy, id, dataset, 0..pause, &mut retries)
                    }));
                    let mut failed = None;
                    if barrier.wait().is_leader() {
                        let between = between.lock().unwrap().take().unwrap();
                        failed = catch_unwind(AssertUnwindSafe(between)).err();
                    }
                    barrier.wait();
                    if let Some(panic) = failed {
                        resume_unwind(panic);
                    }
                    let mut answers = first.unwrap_or_else(|panic| resume_unwind(panic));
                    let rest = pause..dataset.frames.len();
                    answers.extend(stream(&client, proxy, id, dataset, rest, &mut retries));
                    (answers, retries)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

fn assert_as_uninterrupted(results: &[(Vec<Value>, u32)], expected: &[Value]) {
    for (n, (answers, retries)) in results.iter().enumerate() {
        assert!(
            *retries <= MAX_RETRIES,
            "session {n} retried {retries} times"
        );
        assert_eq!(answers, expected, "session {n}");
    }
}

#[test]
fn a_replica_killed_mid_run_loses_no_session_and_no_track() {
    let _one = one_at_a_time();
    let fixture = Fixture::new();
    let expected = uninterrupted(&fixture);
    let cluster = Cluster::up(&fixture, 3, &[]);
    let killed = AtomicUsize::new(0);
    let results = stream_sessions(&cluster.proxy, &fixture, expected.len() / 2, || {
        // Between timesteps: the replica that served the most requests so far.
        let served = cluster.requests_per_replica();
        let busiest = (0..served.len()).max_by_key(|&i| served[i]).unwrap();
        assert!(served[busiest] > 0, "{served:?}");
        signal(cluster.replicas[busiest].pid, "KILL");
        killed.store(busiest + 1, Ordering::SeqCst);
    });
    assert_as_uninterrupted(&results, &expected);
    let killed = killed.load(Ordering::SeqCst);
    for (i, replica) in cluster.replicas.iter().enumerate() {
        assert_eq!(alive(replica.pid), i + 1 != killed, "replica {}", i + 1);
    }
}

#[test]
fn a_rolling_restart_under_load_loses_no_session_and_no_track() {
    let _one = one_at_a_time();
    let fixture = Fixture::new();
    let expected = uninterrupted(&fixture);
    let cluster = Arc::new(Mutex::new(Cluster::up(&fixture, 3, &[])));
    let old: Vec<u32> = cluster.lock().unwrap().pids();
    let proxy = cluster.lock().unwrap().proxy.clone();
    let restarter = {
        let cluster = Arc::clone(&cluster);
        std::thread::spawn(move || {
            for i in 1..=3 {
                cluster.lock().unwrap().restart(i);
            }
        })
    };
    // The sessions stream while the restarts go on; the last halves wait for them to end.
    let results = stream_sessions(&proxy, &fixture, expected.len() - 2, || {
        restarter.join().unwrap();
    });
    assert_as_uninterrupted(&results, &expected);
    let cluster = cluster.lock().unwrap();
    for (i, replica) in cluster.replicas.iter().enumerate() {
        assert_ne!(replica.pid, old[i + 1], "replica {} restarted", i + 1);
        assert!(alive(replica.pid), "replica {}", i + 1);
    }
}

#[test]
fn a_paused_store_answers_503_and_the_session_resumes_with_the_same_tracks() {
    let _one = one_at_a_time();
    let fixture = Fixture::new();
    let expected = uninterrupted(&fixture);
    let cluster = Cluster::up(&fixture, 3, &[("state_store_timeout_ms", "500")]);
    let dataset = fixture.dataset();
    let client = client();
    let session = open(&cluster.proxy, &inline_session(&dataset));
    let split = expected.len() / 2;
    let mut retries = 0;
    let mut answers = stream(
        &client,
        &cluster.proxy,
        &session,
        &dataset,
        0..split,
        &mut retries,
    );

    signal(cluster.redis.pid, "STOP");
    let frame = dataset.frames[split].frame;
    let images = serve_support::frame_images(&dataset, frame);
    let response = client
        .post(format!("{}/v1/sessions/{session}/frames", cluster.proxy))
        .multipart(serve_support::form(&frame.to_string(), &images))
        .send()
        .unwrap();
    let status = response.status().as_u16();
    let retry_after = response.headers().contains_key("retry-after");
    let body: Value = response.json().unwrap();
    assert_eq!(status, 503, "{body}");
    assert!(retry_after, "{body}");
    assert_eq!(body["error"]["code"], "store_unavailable", "{body}");
    for replica in &cluster.replicas {
        assert!(
            alive(replica.pid),
            "a replica exited while Redis was paused"
        );
    }
    signal(cluster.redis.pid, "CONT");

    // The same timestep again, then the rest: as if nothing had happened.
    answers.extend(stream(
        &client,
        &cluster.proxy,
        &session,
        &dataset,
        split..expected.len(),
        &mut retries,
    ));
    assert_eq!(retries, 0);
    assert_eq!(answers, expected);
}
