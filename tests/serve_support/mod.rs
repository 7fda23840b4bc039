//! Shared by the `serve_*` tests: a tiny model, a small synthetic dataset, the real `mcmot
//! serve` binary on 127.0.0.1 with a port of its own, and a client for its API.
#![allow(dead_code)]
pub mod spec;

use mcmot::dataset::Dataset;
use mcmot::serve::wire::CreateSession;
use mcmot::track::stored_config::store_tracker_config;
use mcmot::track::{LearnedConfig, SortConfig, SortHeatmapConfig, TrackerConfig};
use reqwest::blocking::{multipart, Client, Response};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

pub const BIN: &str = env!("CARGO_BIN_EXE_mcmot");
pub const FRAMES: usize = 24;
/// Low enough that the untrained tiny model starts, keeps and loses tracks.
pub const THRESHOLD: &str = "0.25";
const LISTENING_PREFIX: &str = "mcmot serve listening on ";

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A random `tiny-bev` checkpoint, a 2-camera synthetic dataset at the model's size, and a
/// scenes directory whose one scene (`synth-duo`) is that dataset's calibration.
pub struct Fixture {
    pub dir: tempfile::TempDir,
    pub checkpoint: PathBuf,
    pub data: PathBuf,
    pub scenes: PathBuf,
    /// The kind the server tracks with (`queries` unless `with_association_heads`).
    pub tracker_kind: &'static str,
}

pub fn run_ok(args: &[&str]) {
    succeeds(Command::new(BIN).args(args), args);
}

/// `mcmot init` on torch's scalar kernels: its vectorised random kernels draw other numbers on
/// other CPUs (AVX2, AVX-512), and the fixture's random model must be the same on every machine.
fn init_ok(args: &[&str]) {
    let args = [&["init"], args].concat();
    succeeds(
        Command::new(BIN)
            .args(&args)
            .env("ATEN_CPU_CAPABILITY", "default"),
        &args,
    );
}

fn succeeds(command: &mut Command, args: &[&str]) {
    let output = command.env("MCMOT_THREADS", "1").output().unwrap();
    assert!(
        output.status.success(),
        "mcmot {args:?} failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
}

impl Fixture {
    pub fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        let checkpoint = dir.path().join("tiny.safetensors");
        let data = dir.path().join("data");
        let config = repo().join("configs/model/tiny-bev.toml");
        let scene = repo().join("configs/scenes/wildtrack.toml");
        init_ok(&[
            "--config",
            path(&config),
            "--out",
            path(&checkpoint),
            "--seed",
            "0",
        ]);
        let frames = FRAMES.to_string();
        run_ok(&[
            "synth",
            "--scene",
            path(&scene),
            "--out",
            path(&data),
            "--frames",
            &frames,
            "--seed",
            "3",
            "--width",
            "96",
            "--height",
            "64",
            "--people",
            "6",
            "--cameras",
            "C1,C5",
        ]);
        let scenes = dir.path().join("scenes");
        std::fs::create_dir_all(&scenes).unwrap();
        let own = std::fs::read_to_string(data.join("scene.toml")).unwrap();
        let own = own.replacen("name = \"wildtrack\"", "name = \"synth-duo\"", 1);
        let calibrations = data.join("calibrations");
        std::fs::write(
            scenes.join("synth-duo.toml"),
            format!(
                "calibrations = {:?}\n{own}",
                calibrations.display().to_string()
            ),
        )
        .unwrap();
        Self {
            dir,
            checkpoint,
            data,
            scenes,
            tracker_kind: "queries",
        }
    }

    /// The fixture with a random `tiny-bev-heads` checkpoint (association heads) in place of
    /// `tiny-bev`, storing a `sort-heatmap` config that reads the motion head and the
    /// embeddings, so a session's tracks depend on the motion features it keeps.
    pub fn with_association_heads() -> Self {
        let mut fixture = Self::new();
        let config = repo().join("configs/model/tiny-bev-heads.toml");
        std::fs::remove_file(&fixture.checkpoint).unwrap();
        init_ok(&[
            "--config",
            path(&config),
            "--out",
            path(&fixture.checkpoint),
            "--seed",
            "0",
        ]);
        let tracker = TrackerConfig::SortHeatmap(SortHeatmapConfig {
            sort: SortConfig {
                det_thresh: 0.1,
                track_thresh: 0.05,
                min_hits: 1,
                ..SortConfig::default()
            },
            learned: LearnedConfig {
                motion_weight: 1.0,
                embedding_weight: 1.0,
                ..LearnedConfig::default()
            },
            ..SortHeatmapConfig::default()
        });
        store_tracker_config(&fixture.checkpoint, &tracker, &fixture.checkpoint).unwrap();
        fixture.tracker_kind = "sort-heatmap";
        fixture
    }

    pub fn dataset(&self) -> Dataset {
        Dataset::open(&self.data, None).unwrap()
    }

    /// The server with the test thresholds and these `MCMOT_SERVE_*` settings on top.
    pub fn serve(&self, settings: &[(&str, &str)]) -> Server {
        Server::start(self, settings)
    }
}

/// A finished command's stdout; a failure shows its status, stdout and stderr.
pub fn checked(what: &str, output: Output) -> String {
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(
        output.status.success(),
        "{what} failed ({}):\n{stdout}\n{}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    stdout
}

pub fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

pub struct Server {
    child: Option<Child>,
    pub url: String,
}

impl Server {
    fn start(fixture: &Fixture, settings: &[(&str, &str)]) -> Self {
        let mut command = Command::new(BIN);
        command
            .args([
                "serve",
                "--config",
                path(&repo().join("configs/serve.toml")),
            ])
            .args([
                "--model",
                path(&fixture.checkpoint),
                "--listen",
                "127.0.0.1:0",
            ])
            .env("MCMOT_THREADS", "1")
            // The tests follow the track-query state; configs/serve.toml may name another kind.
            .env("MCMOT_SERVE_TRACKER_KIND", fixture.tracker_kind)
            .env("MCMOT_SERVE_SCENES_DIR", path(&fixture.scenes))
            .env("RUST_LOG", "warn");
        // The SORT kinds keep the thresholds their checkpoint stores.
        if fixture.tracker_kind == "queries" {
            command
                .env("MCMOT_SERVE_DET_THRESH", THRESHOLD)
                .env("MCMOT_SERVE_TRACK_THRESH", THRESHOLD)
                .env("MCMOT_SERVE_REID_THRESH", THRESHOLD);
        }
        for (key, value) in settings {
            command.env(format!("MCMOT_SERVE_{}", key.to_uppercase()), value);
        }
        Self::spawn(command)
    }

    /// Starts `command`, an `mcmot serve` on 127.0.0.1 port 0, and waits for the address it
    /// listens on; the server is killed when this is dropped.
    pub fn spawn(mut command: Command) -> Self {
        let mut child = command
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let address = line
            .trim()
            .strip_prefix(LISTENING_PREFIX)
            .unwrap_or_else(|| panic!("mcmot serve did not start (said {line:?})"));
        assert!(address.starts_with("http://127.0.0.1:"), "{address}");
        Self {
            child: Some(child),
            url: address.to_owned(),
        }
    }

    pub fn pid(&self) -> u32 {
        self.child.as_ref().unwrap().id()
    }

    pub fn terminate(&self) {
        let status = Command::new("kill")
            .args(["-TERM", &self.pid().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
    }

    /// Waits (bounded) for the process to exit after a signal.
    pub fn wait_exit(mut self) -> ExitStatus {
        let mut child = self.child.take().unwrap();
        wait_bounded(&mut child, Duration::from_secs(60)).expect("mcmot serve did not exit")
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

pub fn wait_bounded(child: &mut Child, limit: Duration) -> Option<ExitStatus> {
    let start = Instant::now();
    while start.elapsed() < limit {
        if let Some(status) = child.try_wait().unwrap() {
            return Some(status);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = child.kill();
    None
}

pub fn client() -> Client {
    Client::builder()
        .timeout(Duration::from_secs(120))
        .build()
        .unwrap()
}

/// The dataset's own calibration as an inline session request.
pub fn inline_session(dataset: &Dataset) -> Value {
    serde_json::to_value(CreateSession::inline(dataset)).unwrap()
}

pub fn open_session(client: &Client, url: &str, body: &Value) -> String {
    let response = client
        .post(format!("{url}/v1/sessions"))
        .json(body)
        .send()
        .unwrap();
    assert_eq!(response.status(), 201);
    let info: Value = response.json().unwrap();
    info["session_id"].as_str().unwrap().to_owned()
}

/// Named multipart parts: (part name, bytes).
pub type Parts = Vec<(String, Vec<u8>)>;

/// The encoded image files of one dataset frame, by camera id, in camera order.
pub fn frame_images(dataset: &Dataset, frame: u32) -> Parts {
    (0..dataset.cameras.len())
        .map(|c| {
            let bytes = std::fs::read(dataset.image_path(frame, c).unwrap()).unwrap();
            (dataset.cameras[c].name.clone(), bytes)
        })
        .collect()
}

/// A multipart form of raw parts: (name, bytes), in the order given.
pub fn form(timestep: &str, parts: &[(String, Vec<u8>)]) -> multipart::Form {
    let mut form = multipart::Form::new().text("timestep", timestep.to_owned());
    for (name, bytes) in parts {
        form = form.part(
            name.clone(),
            multipart::Part::bytes(bytes.clone()).file_name(format!("{name}.png")),
        );
    }
    form
}

pub fn post_frame(client: &Client, url: &str, session: &str, form: multipart::Form) -> Response {
    client
        .post(format!("{url}/v1/sessions/{session}/frames"))
        .multipart(form)
        .send()
        .unwrap()
}

pub fn get_json(client: &Client, url: &str) -> (u16, Value) {
    let response = client.get(url).send().unwrap();
    let status = response.status().as_u16();
    (status, response.json().unwrap())
}

/// Asserts the one error shape and returns the code and field.
pub fn error_of(body: &Value) -> (String, Option<String>) {
    let error = body
        .get("error")
        .unwrap_or_else(|| panic!("not the error shape: {body}"));
    let object = error.as_object().unwrap();
    assert_eq!(
        object.len(),
        3,
        "error has exactly code, message, field: {body}"
    );
    assert!(!error["message"].as_str().unwrap().is_empty());
    (
        error["code"].as_str().unwrap().to_owned(),
        error["field"].as_str().map(str::to_owned),
    )
}

/// The service's `/metrics` text.
pub fn metrics_text(client: &Client, url: &str) -> String {
    client
        .get(format!("{url}/metrics"))
        .send()
        .unwrap()
        .text()
        .unwrap()
}

/// Runs `mcmot` (the test build) in the repository with one torch thread; its stdout.
pub fn mcmot_stdout(args: &[&str]) -> String {
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(args)
        .current_dir(repo())
        .env("MCMOT_THREADS", "1")
        .output()
        .unwrap();
    checked(&format!("mcmot {args:?}"), output)
}

/// The venv's python with the client package on its path, once it can import `modules`
/// (comma-separated; the Makefile's client stamp installs them).
pub fn client_python(modules: &str) -> Command {
    let python = repo().join(".venv/bin/python");
    let probe = Command::new(&python)
        .args(["-c", &format!("import {modules}")])
        .output();
    assert!(
        probe.is_ok_and(|o| o.status.success()),
        "{} lacks one of {modules}: run `make test`, which installs scripts/requirements-client.txt",
        python.display()
    );
    let mut command = Command::new(python);
    command
        .current_dir(repo())
        .env("PYTHONPATH", repo().join("clients/python/src"))
        .env("PYTHONDONTWRITEBYTECODE", "1");
    command
}
