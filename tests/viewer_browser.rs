//! The live viewer: its event stream over HTTP (state first, then one event per answered
//! timestep, frames only where allowed and asked for, nothing without the token), and the
//! page itself in headless Chromium, which must draw on its map and camera frames what the
//! stream sent while it watched. All on the bundled model and a short synthetic sequence.
mod serve_support;

use base64::Engine;
use reqwest::blocking::{Client, Response};
use reqwest::header::{HeaderMap, HeaderValue, AUTHORIZATION};
use serde_json::{json, Value};
use serve_support::{
    error_of, form, frame_images, inline_session, path, repo, run_ok, Server, BIN,
};
use std::collections::{BTreeSet, HashMap};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const CHROMIUM: &str = "/usr/bin/chromium";
/// The tests' short sequence: three cameras, few people, `BEFORE + AFTER` timesteps.
const CAMERAS: &str = "C1,C3,C5";
/// Timesteps answered before the page connects (its first event is their state), and after.
const BEFORE: u32 = 3;
const AFTER: u32 = 5;
/// `mcmot serve` on the bundled model with its stored tracker, port 0, these settings.
fn serve(settings: &[(&str, &str)]) -> Server {
    let mut command = Command::new(BIN);
    command
        .args(["serve", "--config"])
        .arg(repo().join("configs/serve.toml"))
        .arg("--model")
        .arg(repo().join("models/default.safetensors"))
        .args(["--listen", "127.0.0.1:0"])
        .current_dir(repo())
        .env("MCMOT_THREADS", "1")
        .env("RUST_LOG", "warn");
    for (key, value) in settings {
        command.env(format!("MCMOT_SERVE_{}", key.to_uppercase()), value);
    }
    Server::spawn(command)
}

/// A WILDTRACK-geometry sequence at the bundled model's size.
fn synth(dir: &Path, frames: u32, people: u32, cameras: &str) -> mcmot::dataset::Dataset {
    let data = dir.join("data");
    let (frames, people) = (frames.to_string(), people.to_string());
    run_ok(&[
        "synth",
        "--scene",
        path(&repo().join("configs/scenes/wildtrack.toml")),
        "--out",
        path(&data),
        "--frames",
        &frames,
        "--people",
        &people,
        "--seed",
        "5",
        "--cameras",
        cameras,
    ]);
    mcmot::dataset::Dataset::open(&data, None).unwrap()
}

fn client_with(token: Option<&str>) -> Client {
    let mut headers = HeaderMap::new();
    if let Some(token) = token {
        let value = HeaderValue::from_str(&format!("Bearer {token}")).unwrap();
        headers.insert(AUTHORIZATION, value);
    }
    Client::builder()
        .default_headers(headers)
        .timeout(Duration::from_secs(120))
        .build()
        .unwrap()
}

fn open_session(client: &Client, url: &str, body: &Value) -> String {
    let response = client
        .post(format!("{url}/v1/sessions"))
        .json(body)
        .send()
        .unwrap();
    assert_eq!(response.status(), 201);
    response.json::<Value>().unwrap()["session_id"]
        .as_str()
        .unwrap()
        .to_owned()
}

fn with_frames(dataset: &mcmot::dataset::Dataset) -> Value {
    let mut body = inline_session(dataset);
    body["viewer_frames"] = json!(true);
    body
}

/// Posts the dataset's `step`th frame as timestep `step`; the answer.
fn post(
    client: &Client,
    url: &str,
    session: &str,
    dataset: &mcmot::dataset::Dataset,
    step: u32,
) -> Value {
    let images = frame_images(dataset, dataset.frames[step as usize].frame);
    let response = client
        .post(format!("{url}/v1/sessions/{session}/frames"))
        .multipart(form(&step.to_string(), &images))
        .send()
        .unwrap();
    assert_eq!(response.status(), 200);
    response.json().unwrap()
}

/// Reads Server-Sent Events off a response: `(event name, data)` of the next event, keep-alive
/// comments skipped.
struct Events(BufReader<Response>);

impl Events {
    fn next(&mut self) -> (String, Value) {
        let (mut name, mut data) = (String::new(), String::new());
        loop {
            let mut line = String::new();
            assert!(self.0.read_line(&mut line).unwrap() > 0, "the stream ended");
            let line = line.trim_end_matches(['\r', '\n']);
            if line.is_empty() && !data.is_empty() {
                return (name, serde_json::from_str(&data).unwrap());
            }
            if let Some(value) = line.strip_prefix("event:") {
                name = value.trim().to_owned();
            } else if let Some(value) = line.strip_prefix("data:") {
                data.push_str(value.trim_start());
            }
        }
    }
}

fn events(client: &Client, url: &str, session: &str) -> Events {
    let response = client
        .get(format!("{url}/v1/sessions/{session}/events"))
        .send()
        .unwrap();
    assert_eq!(response.status(), 200);
    assert_eq!(response.headers()["content-type"], "text/event-stream");
    Events(BufReader::new(response))
}

fn track_ids(tracks: &Value) -> BTreeSet<u64> {
    tracks
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["track_id"].as_u64().unwrap())
        .collect()
}

#[test]
fn the_event_stream_needs_the_token_and_carries_frames_only_for_sessions_that_asked() {
    let dir = tempfile::tempdir().unwrap();
    let dataset = synth(dir.path(), BEFORE + AFTER, 6, CAMERAS);
    let server = serve(&[
        ("auth_tokens", "viewer-token,other-token"),
        ("viewer_frames", "true"),
    ]);
    let url = server.url.as_str();
    let owner = client_with(Some("viewer-token"));
    let watched = open_session(&owner, url, &with_frames(&dataset));
    let plain = open_session(&owner, url, &inline_session(&dataset));

    // The page is open; the data it shows is not.
    let page = client_with(None)
        .get(format!("{url}/viewer"))
        .send()
        .unwrap();
    assert_eq!(page.status(), 200);
    assert!(page.headers()["content-type"]
        .to_str()
        .unwrap()
        .starts_with("text/html"));
    assert!(page.text().unwrap().contains("/viewer/viewer.js"));
    for (client, status) in [
        (client_with(None), 401),
        (client_with(Some("other-token")), 404),
    ] {
        let response = client
            .get(format!("{url}/v1/sessions/{watched}/events"))
            .send()
            .unwrap();
        assert_eq!(response.status().as_u16(), status);
        error_of(&response.json().unwrap());
    }

    let mut stream = events(&owner, url, &watched);
    let mut plain_stream = events(&owner, url, &plain);
    plain_stream.next();
    let (name, first) = stream.next();
    assert_eq!(name, "timestep");
    assert_eq!(first["session_id"], watched.as_str());
    assert!(first["timestep"].is_null() && first["frames"].as_array().unwrap().is_empty());
    let info: Value = owner
        .get(format!("{url}/v1/sessions/{watched}"))
        .send()
        .unwrap()
        .json()
        .unwrap();
    assert_eq!(
        (info["viewers"].as_u64(), info["viewer_frames"].as_bool()),
        (Some(1), Some(true))
    );

    for frame in 0..2 {
        let answer = post(&owner, url, &watched, &dataset, frame);
        let (_, event) = stream.next();
        assert_eq!(event["timestep"], frame);
        assert_eq!(
            event["tracks"], answer["tracks"],
            "the event is the answer's tracks"
        );
        let frames = event["frames"].as_array().unwrap();
        let cameras: Vec<&str> = frames
            .iter()
            .map(|f| f["camera"].as_str().unwrap())
            .collect();
        assert_eq!(cameras, CAMERAS.split(',').collect::<Vec<_>>());
        for frame in frames {
            let jpeg = base64::engine::general_purpose::STANDARD
                .decode(frame["jpeg_base64"].as_str().unwrap())
                .unwrap();
            let image =
                image::load_from_memory_with_format(&jpeg, image::ImageFormat::Jpeg).unwrap();
            assert_eq!(
                (image.width(), image.height()),
                (480, 270),
                "at most 480 px a side"
            );
            assert_eq!(frame["width"], 480);
        }
        post(&owner, url, &plain, &dataset, frame);
        let (_, event) = plain_stream.next();
        assert_eq!(event["timestep"], frame);
        assert!(
            event["frames"].as_array().unwrap().is_empty(),
            "this session did not ask"
        );
    }

    // A server that does not allow frames says so when a session asks.
    let strict = serve(&[]);
    let response = client_with(None)
        .post(format!("{}/v1/sessions", strict.url))
        .json(&with_frames(&dataset))
        .send()
        .unwrap();
    assert_eq!(response.status(), 422);
    let (code, field) = error_of(&response.json().unwrap());
    assert_eq!(
        (code.as_str(), field.as_deref()),
        ("viewer_frames_disabled", Some("viewer_frames"))
    );
}

/// Headless Chromium driven over the DevTools protocol: one page, its JS evaluated, its
/// screenshot taken.
struct Browser {
    child: Child,
    page: tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<std::net::TcpStream>>,
    next_id: u64,
    _profile: tempfile::TempDir,
}

impl Browser {
    fn start() -> Self {
        assert!(
            Path::new(CHROMIUM).exists(),
            "{CHROMIUM} is missing: `make test` installs it (apt-get install chromium)"
        );
        let profile = tempfile::tempdir().unwrap();
        let mut child = Command::new(CHROMIUM)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--no-first-run",
                "--hide-scrollbars",
                "--remote-debugging-address=127.0.0.1",
                "--remote-debugging-port=0",
                "--window-size=1600,1000",
            ])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg("about:blank")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // It says where its DevTools listen on stderr; the rest of stderr is drained.
        let mut stderr = BufReader::new(child.stderr.take().unwrap());
        let devtools = loop {
            let mut line = String::new();
            assert!(
                stderr.read_line(&mut line).unwrap() > 0,
                "chromium quit on start"
            );
            if let Some(url) = line.trim().strip_prefix("DevTools listening on ") {
                break url.to_owned();
            }
        };
        std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
        let port = devtools
            .strip_prefix("ws://127.0.0.1:")
            .and_then(|rest| rest.split('/').next())
            .unwrap_or_else(|| panic!("unexpected DevTools address {devtools}"));
        let targets: Value = client_with(None)
            .get(format!("http://127.0.0.1:{port}/json/list"))
            .send()
            .unwrap()
            .json()
            .unwrap();
        let page = targets
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["type"] == "page")
            .expect("chromium opened a page");
        let (page, _) =
            tungstenite::connect(page["webSocketDebuggerUrl"].as_str().unwrap()).unwrap();
        Self {
            child,
            page,
            next_id: 0,
            _profile: profile,
        }
    }

    /// One DevTools command and its result (events in between are skipped).
    fn call(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let command = json!({ "id": id, "method": method, "params": params });
        self.page
            .send(tungstenite::Message::text(command.to_string()))
            .unwrap();
        loop {
            let message = self.page.read().unwrap();
            let Ok(text) = message.to_text() else {
                continue;
            };
            let Ok(reply) = serde_json::from_str::<Value>(text) else {
                continue;
            };
            if reply["id"] == id {
                assert!(reply["error"].is_null(), "{method}: {}", reply["error"]);
                return reply["result"].clone();
            }
        }
    }

    fn evaluate(&mut self, expression: &str) -> Value {
        let result = self.call(
            "Runtime.evaluate",
            json!({ "expression": expression, "returnByValue": true, "awaitPromise": true }),
        );
        assert!(
            result["exceptionDetails"].is_null(),
            "{expression}: {result}"
        );
        result["result"]["value"].clone()
    }

    /// What the page says it shows (`<body data-*>`).
    fn shown(&mut self) -> Value {
        // Until the new page has parsed its body, the old one (or none) is there.
        self.evaluate("document.body ? { ...document.body.dataset } : {}")
    }

    /// Waits (bounded) until the page's `data-*` satisfy `done`.
    fn wait_until(&mut self, what: &str, done: impl Fn(&Value) -> bool) -> Value {
        let start = Instant::now();
        loop {
            let shown = self.shown();
            if done(&shown) {
                return shown;
            }
            assert!(
                start.elapsed() < Duration::from_secs(60),
                "the page never {what}: it shows {shown}"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn screenshot(&mut self, png: &Path) {
        let shot = self.call("Page.captureScreenshot", json!({ "format": "png" }));
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(shot["data"].as_str().unwrap())
            .unwrap();
        std::fs::write(png, bytes).unwrap();
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The attributes of every `<tag ...>` start tag of serialized HTML (values are quoted with
/// `"`, which they never contain unescaped).
fn tags<'a>(html: &'a str, tag: &str) -> Vec<HashMap<&'a str, &'a str>> {
    let open = format!("<{tag} ");
    html.match_indices(&open)
        .map(|(start, _)| {
            let body = &html[start + open.len()..];
            let mut rest = &body[..body.find('>').unwrap()];
            let mut attributes = HashMap::new();
            while let Some(eq) = rest.find("=\"") {
                let value = &rest[eq + 2..];
                let end = value.find('"').unwrap();
                attributes.insert(rest[..eq].trim(), &value[..end]);
                rest = &value[end + 1..];
            }
            attributes
        })
        .collect()
}

/// The page watches a session from timestep `BEFORE` on, on a server with auth on: first
/// without the token (nothing shows), then with it typed in. Its HTML once it has shown the
/// last timestep, and every answer; `screenshot` gets the page as it shows that timestep.
fn watch_in_browser(
    dataset: &mcmot::dataset::Dataset,
    steps: u32,
    screenshot: &Path,
) -> (String, Vec<Value>) {
    let server = serve(&[("auth_tokens", "viewer-token"), ("viewer_frames", "true")]);
    let url = server.url.as_str();
    let client = client_with(Some("viewer-token"));
    let session = open_session(&client, url, &with_frames(dataset));
    let mut answers: Vec<Value> = (0..BEFORE)
        .map(|step| post(&client, url, &session, dataset, step))
        .collect();
    let mut browser = Browser::start();
    browser.call("Page.enable", json!({}));
    browser.call(
        "Emulation.setDeviceMetricsOverride",
        json!({ "width": 1600, "height": 1000, "deviceScaleFactor": 1, "mobile": false }),
    );
    browser.call(
        "Page.navigate",
        json!({ "url": format!("{url}/viewer#session={session}") }),
    );
    let refused = browser.wait_until("said it needs the token", |s| s["state"] == "error");
    assert_eq!(refused["frames"], "0");
    browser.evaluate(
        "const token = document.getElementById('token'); token.value = 'viewer-token'; \
         token.dispatchEvent(new Event('change'))",
    );
    browser.wait_until("went live", |s| s["state"] == "live");
    assert_eq!(
        browser.evaluate("sessionStorage.getItem('mcmot-viewer-token')"),
        "viewer-token",
        "the token stays in the tab"
    );
    answers.extend((BEFORE..steps).map(|step| post(&client, url, &session, dataset, step)));
    let last = (steps - 1).to_string();
    browser.wait_until("showed the last timestep", |s| {
        s["timestep"] == last.as_str()
    });
    let html = browser
        .evaluate("document.documentElement.outerHTML")
        .as_str()
        .unwrap()
        .to_owned();
    browser.screenshot(screenshot);
    assert!(
        !browser
            .evaluate("location.href")
            .as_str()
            .unwrap()
            .contains("viewer-token"),
        "the token never goes into the URL"
    );
    // Closing the session ends its stream; the page says so and keeps the last picture.
    let response = client
        .delete(format!("{url}/v1/sessions/{session}"))
        .send()
        .unwrap();
    assert_eq!(response.status(), 204);
    browser.wait_until("saw the session close", |s| s["state"] == "closed");
    (html, answers)
}

#[test]
fn the_page_draws_the_tracks_and_frames_the_stream_sent_while_it_watched() {
    let dir = tempfile::tempdir().unwrap();
    let dataset = synth(dir.path(), BEFORE + AFTER, 6, CAMERAS);
    let png = dir.path().join("viewer.png");
    let (html, answers) = watch_in_browser(&dataset, BEFORE + AFTER, &png);
    let last = answers.last().unwrap();
    let last_step = (BEFORE + AFTER - 1).to_string();

    let body = &tags(&html, "body")[0];
    assert_eq!(body["data-timestep"], last_step);
    let events: usize = body["data-events"].parse().unwrap();
    assert!(
        events >= 2,
        "the state at connecting, then streamed timesteps: {events}"
    );

    // The map: every live track of the last answer, each with its recent path.
    let drawn: BTreeSet<u64> = tags(&html, "g")
        .iter()
        .filter(|a| a.get("class").is_some_and(|c| c.starts_with("track ")))
        .map(|a| a["data-track-id"].parse().unwrap())
        .collect();
    assert!(!drawn.is_empty(), "the bundled model tracks people here");
    assert_eq!(drawn, track_ids(&last["tracks"]));
    assert_eq!(body["data-tracks"], drawn.len().to_string());
    assert_eq!(
        tags(&html, "circle").len(),
        drawn.len(),
        "one cylinder each"
    );
    let longest_path = tags(&html, "polyline")
        .iter()
        .map(|a| a["points"].split_whitespace().count())
        .max()
        .unwrap();
    assert!(longest_path >= 2, "tracks show where they have been");

    // The cameras: each shows the last timestep's frame and its tracks' boxes.
    let cameras = tags(&html, "figure");
    assert_eq!(cameras.len(), dataset.cameras.len());
    for camera in &cameras {
        let id = camera["data-camera"];
        assert_eq!(
            camera["data-timestep"], last_step,
            "camera {id}: its latest frame"
        );
        let expected = last["tracks"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|t| t["status"] == "active")
            .filter(|t| {
                t["boxes"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|b| b["camera"] == id && b["visible"] == true && !b["bbox"].is_null())
            })
            .count();
        assert_eq!(
            camera["data-boxes"],
            expected.to_string(),
            "camera {id}: its boxes"
        );
    }
    let images = tags(&html, "img");
    assert_eq!(images.len(), dataset.cameras.len());
    assert!(images
        .iter()
        .all(|i| i["src"].starts_with("data:image/jpeg;base64,")));
    let frames: usize = body["data-frames"].parse().unwrap();
    assert!(
        frames >= dataset.cameras.len(),
        "each camera got frames from the stream: {frames}"
    );
    let shot = image::open(&png).unwrap();
    assert_eq!((shot.width(), shot.height()), (1600, 1000));
}
