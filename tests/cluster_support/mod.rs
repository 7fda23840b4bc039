//! A local cluster for tests/cluster.rs: `scripts/cluster.sh up N` (Redis, N `mcmot serve`
//! replicas of the test build serving the fixture's tiny model, HAProxy with
//! deploy/haproxy.cfg) in a state directory of its own, stopped by `down` when dropped. Also a
//! client that streams the fixture's frames through the proxy and retries what a client may.
#![allow(dead_code)]

use crate::serve_support::{self, frame_images, Fixture, BIN, THRESHOLD};
use mcmot::dataset::Dataset;
use reqwest::blocking::Client;
use serde_json::Value;
use std::io::{Read, Write};
use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::Duration;

/// How long cluster.sh waits for one process to be ready or to exit.
const WAIT_S: &str = "90";

pub fn script() -> PathBuf {
    serve_support::repo().join("scripts/cluster.sh")
}

/// A process cluster.sh started: its pid and URL.
#[derive(Debug, Clone, PartialEq)]
pub struct Process {
    pub pid: u32,
    pub url: String,
}

pub struct Cluster {
    pub dir: tempfile::TempDir,
    pub proxy: String,
    pub replicas: Vec<Process>,
    pub redis: Process,
    /// What `up` printed.
    pub lines: String,
    down: bool,
}

/// The `MCMOT_SERVE_*` settings `Fixture::serve` gives its server, as variables.
fn fixture_env(fixture: &Fixture) -> Vec<(String, String)> {
    let mut env = vec![
        ("MODEL", serve_support::path(&fixture.checkpoint)),
        ("SCENES_DIR", serve_support::path(&fixture.scenes)),
        ("TRACKER_KIND", fixture.tracker_kind),
    ];
    // The SORT kinds keep the thresholds their checkpoint stores.
    if fixture.tracker_kind == "queries" {
        env.extend([
            ("DET_THRESH", THRESHOLD),
            ("TRACK_THRESH", THRESHOLD),
            ("REID_THRESH", THRESHOLD),
        ]);
    }
    env.into_iter()
        .map(|(k, v)| (format!("MCMOT_SERVE_{k}"), v.to_owned()))
        .collect()
}

impl Cluster {
    /// `cluster.sh up n` with the fixture's model and these `MCMOT_SERVE_*` settings (keys
    /// as `Fixture::serve` takes them) on top.
    pub fn up(fixture: &Fixture, n: usize, settings: &[(&str, &str)]) -> Self {
        let dir = tempfile::tempdir().unwrap();
        let mut command = Self::command(dir.path().to_path_buf());
        command.args(["up", &n.to_string()]);
        command.envs(fixture_env(fixture));
        // One model forward per timestep, as the single server compared against runs it:
        // the tests are about where sessions go, not about batching.
        command.env("MCMOT_SERVE_MAX_BATCH", "1");
        // Every session decodes at once; a decode 503 is no failover retry.
        command.env("MCMOT_SERVE_MAX_CONCURRENT_DECODES", "16");
        for (key, value) in settings {
            command.env(format!("MCMOT_SERVE_{}", key.to_uppercase()), value);
        }
        let mut cluster = Self {
            dir,
            proxy: String::new(),
            replicas: Vec::new(),
            redis: Process {
                pid: 0,
                url: String::new(),
            },
            lines: String::new(),
            down: false,
        };
        // Dropped on a failed `up` too: `down` stops whatever it left.
        let stdout = checked("cluster.sh up", command.output().unwrap());
        cluster.lines = stdout.clone();
        for line in stdout.lines() {
            let words: Vec<&str> = line.split_whitespace().collect();
            match words.as_slice() {
                ["proxy", url] => cluster.proxy = (*url).to_owned(),
                ["replica", i, pid, url] => {
                    assert_eq!(i.parse::<usize>().unwrap(), cluster.replicas.len() + 1);
                    cluster.replicas.push(Process {
                        pid: pid.parse().unwrap(),
                        url: (*url).to_owned(),
                    })
                }
                ["redis", pid, url] => {
                    cluster.redis = Process {
                        pid: pid.parse().unwrap(),
                        url: (*url).to_owned(),
                    }
                }
                _ => panic!("cluster.sh up printed {line:?}"),
            }
        }
        assert_eq!(cluster.replicas.len(), n, "{stdout}");
        assert!(cluster.proxy.starts_with("http://127.0.0.1:"), "{stdout}");
        assert!(
            cluster.redis.url.starts_with("redis://127.0.0.1:"),
            "{stdout}"
        );
        cluster
    }

    /// cluster.sh with this cluster's state directory and none of the caller's
    /// `MCMOT_SERVE_*` variables (the test's own settings only).
    fn command(dir: PathBuf) -> Command {
        let mut command = Command::new(script());
        for (name, _) in std::env::vars() {
            if name.starts_with("MCMOT_SERVE_") {
                command.env_remove(name);
            }
        }
        command
            .env("MCMOT_BIN", BIN)
            .env("MCMOT_CLUSTER_DIR", dir)
            .env("MCMOT_CLUSTER_WAIT_S", WAIT_S)
            .env("MCMOT_THREADS", "1")
            .env("RUST_LOG", "warn");
        command
    }

    fn run(&self, args: &[&str]) -> String {
        let mut command = Self::command(self.dir.path().to_path_buf());
        checked(
            &format!("cluster.sh {args:?}"),
            command.args(args).output().unwrap(),
        )
    }

    /// `cluster.sh restart i` (1-based); its new pid.
    pub fn restart(&mut self, i: usize) -> u32 {
        let stdout = self.run(&["restart", &i.to_string()]);
        let words: Vec<&str> = stdout.split_whitespace().collect();
        let [_, index, pid, url] = words.as_slice() else {
            panic!("cluster.sh restart printed {stdout:?}");
        };
        assert_eq!(index.parse::<usize>().unwrap(), i);
        assert_eq!(*url, self.replicas[i - 1].url, "same port after a restart");
        self.replicas[i - 1].pid = pid.parse().unwrap();
        self.replicas[i - 1].pid
    }

    pub fn status(&self) -> String {
        self.run(&["status"])
    }

    pub fn down(&mut self) -> Output {
        self.down = true;
        let mut command = Self::command(self.dir.path().to_path_buf());
        command.arg("down").output().unwrap()
    }

    /// Every pid cluster.sh printed.
    pub fn pids(&self) -> Vec<u32> {
        let mut pids = vec![self.redis.pid];
        pids.extend(self.replicas.iter().map(|r| r.pid));
        pids
    }

    /// The proxy's answer to one runtime API command (the admin port cluster.sh gave it).
    pub fn proxy_admin(&self, command: &str) -> String {
        let port = std::fs::read_to_string(self.dir.path().join("admin.port")).unwrap();
        let mut stream = std::net::TcpStream::connect(("127.0.0.1", port.trim().parse().unwrap()))
            .expect("the proxy's runtime API");
        stream.write_all(format!("{command}\n").as_bytes()).unwrap();
        let mut answer = String::new();
        stream.read_to_string(&mut answer).unwrap();
        answer
    }

    /// Requests the proxy has sent each replica so far (`show stat`'s `stot`), in order.
    pub fn requests_per_replica(&self) -> Vec<u64> {
        let stat = self.proxy_admin("show stat");
        (1..=self.replicas.len())
            .map(|i| {
                let server = format!("r{i}");
                let row: Vec<&str> = stat
                    .lines()
                    .map(|l| l.split(',').collect::<Vec<_>>())
                    .find(|f| f.len() > 7 && f[0] == "mcmot" && f[1] == server)
                    .unwrap_or_else(|| panic!("no {server} in show stat:\n{stat}"));
                row[7].parse().unwrap()
            })
            .collect()
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if !self.down {
            // A test that paused Redis and failed may leave it stopped.
            signal(self.redis.pid, "CONT");
            let _ = self.down();
        }
    }
}

fn checked(what: &str, output: Output) -> String {
    serve_support::checked(what, output)
}

/// `kill -SIGNAL pid`, whatever it answers (the process may be gone).
pub fn signal(pid: u32, name: &str) {
    if pid != 0 {
        let _ = Command::new("kill")
            .args([format!("-{name}"), pid.to_string()])
            .status();
    }
}

/// Running: a zombie (exited, not reaped by whoever adopted it) counts as gone.
pub fn alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state follows the command name's closing parenthesis.
        Ok(stat) => stat
            .rsplit_once(')')
            .is_some_and(|(_, rest)| !rest.trim_start().starts_with('Z')),
        Err(_) => false,
    }
}

/// What a client may retry: the proxy's own 502/503 (the replica's answer lost, or none
/// available), a 503 with Retry-After, or a connection refused or reset.
pub fn retryable(status: u16, retry_after: bool, body: &Value) -> bool {
    let code = body["error"]["code"].as_str().unwrap_or("");
    match status {
        502 => true,
        503 => retry_after || code == "no_replica",
        _ => false,
    }
}

/// One timestep through the proxy, retried (same timestep, same images) as `retryable`
/// allows; `retries` counts the retries. Panics on any other answer.
pub fn post_step(
    client: &Client,
    proxy: &str,
    session: &str,
    dataset: &Dataset,
    frame: u32,
    retries: &mut u32,
) -> Value {
    let images = frame_images(dataset, frame);
    loop {
        let form = serve_support::form(&frame.to_string(), &images);
        match client
            .post(format!("{proxy}/v1/sessions/{session}/frames"))
            .multipart(form)
            .send()
        {
            Ok(response) => {
                let status = response.status().as_u16();
                let retry_after = response.headers().contains_key("retry-after");
                let body: Value = response.json().unwrap_or(Value::Null);
                if status == 200 {
                    return serde_json::json!({
                        "timestep": body["timestep"], "tracks": body["tracks"]
                    });
                }
                assert!(
                    retryable(status, retry_after, &body),
                    "session {session} timestep {frame}: {status} {body}"
                );
            }
            Err(error) => assert!(
                error.is_connect() || error.is_request(),
                "session {session} timestep {frame}: {error}"
            ),
        }
        *retries += 1;
        assert!(
            *retries <= 20,
            "session {session}: retried more than 20 times"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// One session through the proxy: `frames[range]`, each `post_step`ped.
pub fn stream(
    client: &Client,
    proxy: &str,
    session: &str,
    dataset: &Dataset,
    range: std::ops::Range<usize>,
    retries: &mut u32,
) -> Vec<Value> {
    dataset.frames[range]
        .iter()
        .map(|f| post_step(client, proxy, session, dataset, f.frame, retries))
        .collect()
}

/// The answers of one uninterrupted run of every frame on a lone server without a store.
pub fn uninterrupted(fixture: &Fixture) -> Vec<Value> {
    let server = fixture.serve(&[("max_batch", "1")]);
    let client = serve_support::client();
    let dataset = fixture.dataset();
    let session = serve_support::open_session(
        &client,
        &server.url,
        &serve_support::inline_session(&dataset),
    );
    let mut retries = 0;
    let answers = stream(
        &client,
        &server.url,
        &session,
        &dataset,
        0..dataset.frames.len(),
        &mut retries,
    );
    assert_eq!(retries, 0);
    assert!(
        answers
            .iter()
            .any(|a| !a["tracks"].as_array().unwrap().is_empty()),
        "the comparison needs tracks: {answers:?}"
    );
    answers
}
