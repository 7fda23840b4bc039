//! A blocking client of the service's API, for `mcmot replay` and `mcmot bench`: open a
//! session, post one timestep of camera images, close it; opening and posting wait out a full
//! queue.
use super::wire::{CreateSession, FrameAnswer, SessionInfo};
use crate::dataset::Dataset;
use anyhow::{bail, Context, Result};
use reqwest::blocking::{multipart, Client, RequestBuilder, Response};
use reqwest::header::{HeaderMap, HeaderValue, AUTHORIZATION};
use reqwest::StatusCode;
use std::time::Duration;

/// How often one request is retried while the server's queue is full.
const QUEUE_FULL_RETRIES: usize = 100;

/// One camera's encoded image, as posted.
#[derive(Debug, Clone)]
pub struct CameraImage {
    pub camera: String,
    pub file_name: String,
    pub bytes: Vec<u8>,
}

/// The encoded images of one dataset frame, camera by camera, read from disk; a camera with
/// no image file at that frame is left out, as the service allows.
pub fn read_timestep(dataset: &Dataset, frame: u32) -> Result<Vec<CameraImage>> {
    let all: Vec<usize> = (0..dataset.cameras.len()).collect();
    dataset
        .present_images(frame, &all)?
        .into_iter()
        .map(|(camera, path)| {
            let bytes =
                std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
            Ok(CameraImage {
                camera: dataset.cameras[camera].name.clone(),
                file_name: path
                    .file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
                bytes,
            })
        })
        .collect()
}

pub struct ApiClient {
    client: Client,
    base: String,
}

impl ApiClient {
    /// `base` is the service's URL, e.g. http://127.0.0.1:8080; `token`, when the server has
    /// `auth_tokens`, goes with every request as `Authorization: Bearer <token>`.
    pub fn new(base: &str, token: Option<&str>) -> Result<Self> {
        let mut headers = HeaderMap::new();
        if let Some(token) = token {
            if token.trim().is_empty() {
                bail!("--token: must not be empty");
            }
            let mut value = HeaderValue::from_str(&format!("Bearer {token}"))
                .context("--token: must be printable ASCII")?;
            value.set_sensitive(true);
            headers.insert(AUTHORIZATION, value);
        }
        Ok(Self {
            client: Client::builder()
                .timeout(Duration::from_secs(600))
                .default_headers(headers)
                .build()
                .context("cannot build the HTTP client")?,
            base: base.trim_end_matches('/').to_owned(),
        })
    }

    pub fn base(&self) -> &str {
        &self.base
    }

    pub fn open_session(&self, request: &CreateSession) -> Result<SessionInfo> {
        let url = format!("{}/v1/sessions", self.base);
        send_waiting("open a session", || self.client.post(&url).json(request))
    }

    pub fn close_session(&self, session_id: &str) -> Result<()> {
        self.client
            .delete(format!("{}/v1/sessions/{session_id}", self.base))
            .send()
            .context("cannot close the session")?;
        Ok(())
    }

    /// Posts one timestep, with its capture time in seconds when known.
    pub fn post_timestep(
        &self,
        session_id: &str,
        timestep: u32,
        timestamp: Option<f64>,
        images: &[CameraImage],
    ) -> Result<FrameAnswer> {
        let url = format!("{}/v1/sessions/{session_id}/frames", self.base);
        send_waiting(&format!("post timestep {timestep}"), || {
            let mut form = multipart::Form::new().text("timestep", timestep.to_string());
            if let Some(seconds) = timestamp {
                form = form.text("timestamp", seconds.to_string());
            }
            for image in images {
                form = form.part(
                    image.camera.clone(),
                    multipart::Part::bytes(image.bytes.clone()).file_name(image.file_name.clone()),
                );
            }
            self.client.post(&url).multipart(form)
        })
    }
}

/// Sends the request `build` makes and reads its JSON answer; sends it again while the server's
/// queue is full (503 with Retry-After), after the wait the server asks for.
fn send_waiting<T: serde::de::DeserializeOwned>(
    what: &str,
    build: impl Fn() -> RequestBuilder,
) -> Result<T> {
    for _ in 0..QUEUE_FULL_RETRIES {
        let response = build()
            .send()
            .with_context(|| format!("cannot {what}: the server did not answer"))?;
        if response.status() == StatusCode::SERVICE_UNAVAILABLE {
            if let Some(seconds) = retry_after(&response) {
                std::thread::sleep(Duration::from_secs(seconds));
                continue;
            }
        }
        return expect_json(Ok(response), what);
    }
    bail!("cannot {what}: the server's queue stayed full for {QUEUE_FULL_RETRIES} retries")
}

fn retry_after(response: &Response) -> Option<u64> {
    response
        .headers()
        .get(reqwest::header::RETRY_AFTER)?
        .to_str()
        .ok()?
        .parse()
        .ok()
}

fn expect_json<T: serde::de::DeserializeOwned>(
    response: reqwest::Result<Response>,
    what: &str,
) -> Result<T> {
    let response = response.with_context(|| format!("cannot {what}: the server did not answer"))?;
    let status = response.status();
    let text = response
        .text()
        .with_context(|| format!("cannot {what}: no answer body"))?;
    if !status.is_success() {
        bail!("cannot {what}: the server answered {status}: {text}");
    }
    serde_json::from_str(&text).with_context(|| format!("cannot {what}: unexpected answer {text}"))
}
