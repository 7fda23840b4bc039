//! A blocking client of the service's API, for `mcmot replay` and `mcmot bench`: open a
//! session, post one timestep of camera images (waiting out a full queue), close it.
use super::api::{CreateSession, FrameAnswer, SessionInfo};
use crate::dataset::Dataset;
use anyhow::{bail, Context, Result};
use reqwest::blocking::{multipart, Client, Response};
use reqwest::header::{HeaderMap, HeaderValue, AUTHORIZATION};
use reqwest::StatusCode;
use std::time::Duration;

/// How often one timestep is retried while the server's queue is full.
const QUEUE_FULL_RETRIES: usize = 100;

/// One camera's encoded image, as posted.
#[derive(Debug, Clone)]
pub struct CameraImage {
    pub camera: String,
    pub file_name: String,
    pub bytes: Vec<u8>,
}

/// The encoded images of one dataset frame, camera by camera, read from disk.
pub fn read_timestep(dataset: &Dataset, frame: u32) -> Result<Vec<CameraImage>> {
    (0..dataset.cameras.len())
        .map(|camera| {
            let path = dataset.image_path(frame, camera)?;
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
        expect_json(
            self.client
                .post(format!("{}/v1/sessions", self.base))
                .json(request)
                .send(),
            "open a session",
        )
    }

    pub fn close_session(&self, session_id: &str) -> Result<()> {
        self.client
            .delete(format!("{}/v1/sessions/{session_id}", self.base))
            .send()
            .context("cannot close the session")?;
        Ok(())
    }

    /// Posts one timestep; retries while the server's queue is full (503 with Retry-After).
    pub fn post_timestep(
        &self,
        session_id: &str,
        timestep: u32,
        images: &[CameraImage],
    ) -> Result<FrameAnswer> {
        let url = format!("{}/v1/sessions/{session_id}/frames", self.base);
        for _ in 0..QUEUE_FULL_RETRIES {
            let mut form = multipart::Form::new().text("timestep", timestep.to_string());
            for image in images {
                form = form.part(
                    image.camera.clone(),
                    multipart::Part::bytes(image.bytes.clone()).file_name(image.file_name.clone()),
                );
            }
            let response = self
                .client
                .post(&url)
                .multipart(form)
                .send()
                .with_context(|| format!("timestep {timestep}: the server did not answer"))?;
            if response.status() == StatusCode::SERVICE_UNAVAILABLE {
                if let Some(seconds) = retry_after(&response) {
                    std::thread::sleep(Duration::from_secs(seconds));
                    continue;
                }
            }
            return expect_json(Ok(response), &format!("post timestep {timestep}"));
        }
        bail!(
            "timestep {timestep}: the server's queue stayed full for {QUEUE_FULL_RETRIES} retries"
        )
    }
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
