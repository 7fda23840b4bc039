//! The multipart form of `POST /v1/sessions/{id}/frames`: one image part per camera id (any
//! non-empty subset of the session's cameras: a camera that dropped a frame is left out) and
//! a `timestep` field (a `timestamp` optional). Every part is checked against the session's
//! cameras before any image is decoded.
use crate::geometry::Camera;
use crate::serve::error::{truncate_echo, ApiError, MAX_ECHO_CHARS};
use crate::serve::wire::{TIMESTAMP_FIELD, TIMESTEP_FIELD};
use axum::body::{Body, Bytes};
use axum::extract::multipart::{Field, MultipartError};
use axum::extract::{FromRequest, Multipart, Request};
use axum::http::request::Parts;
use sha2::{Digest, Sha256};
use std::collections::HashMap;

/// One timestep's parts, as read from the form; public for tests/parsers_proptest.rs.
pub struct Timestep {
    pub timestep: i64,
    pub timestamp: Option<f64>,
    pub images: HashMap<String, Bytes>,
}

impl Timestep {
    /// What tells a retry of this request from another request for the same timestep: a
    /// SHA-256 of the timestep, the timestamp and every camera's image, in hex. The form's
    /// boundary and part order, which a retry may change, are not in it.
    pub fn digest(&self) -> String {
        let mut hasher = Sha256::new();
        hasher.update(self.timestep.to_le_bytes());
        hasher.update(self.timestamp.map_or(u64::MAX, f64::to_bits).to_le_bytes());
        let mut names: Vec<&String> = self.images.keys().collect();
        names.sort();
        for name in names {
            let image = &self.images[name];
            for part in [name.as_bytes(), image] {
                hasher.update((part.len() as u64).to_le_bytes());
                hasher.update(part);
            }
        }
        hasher
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }

    /// The images in the order of `cameras`, with the index of each one's camera; the
    /// cameras without a part are left out.
    pub fn images_in_order(&mut self, cameras: &[Camera]) -> Vec<(usize, Bytes)> {
        cameras
            .iter()
            .enumerate()
            .filter_map(|(i, c)| Some((i, self.images.remove(&c.name)?)))
            .collect()
    }
}

/// The form of a request already read whole (`parts` and `body`), for a session of `cameras`.
pub async fn read_form(
    parts: Parts,
    body: Bytes,
    cameras: &[Camera],
) -> Result<Timestep, ApiError> {
    // The parts keep the router's body limit, which the multipart reader honours.
    let request = Request::from_parts(parts, Body::from(body));
    let multipart = Multipart::from_request(request, &())
        .await
        .map_err(|e| ApiError::malformed("invalid_multipart", e.body_text()))?;
    let camera_ids: Vec<&str> = cameras.iter().map(|c| c.name.as_str()).collect();
    read_parts(multipart, &camera_ids).await
}

pub async fn read_parts(mut multipart: Multipart, cameras: &[&str]) -> Result<Timestep, ApiError> {
    let mut timestep = None;
    let mut timestamp = None;
    let mut images: HashMap<String, Bytes> = HashMap::new();
    while let Some(field) = multipart.next_field().await.map_err(multipart_error)? {
        let Some(name) = field.name().map(str::to_owned) else {
            return Err(ApiError::malformed(
                "invalid_multipart",
                "a part has no name",
            ));
        };
        if (name == TIMESTEP_FIELD && timestep.is_some())
            || (name == TIMESTAMP_FIELD && timestamp.is_some())
            || images.contains_key(&name)
        {
            return Err(ApiError::invalid(
                "duplicate_part",
                name.as_str(),
                format!(
                    "part `{}` appears twice",
                    truncate_echo(&name, MAX_ECHO_CHARS)
                ),
            ));
        }
        match name.as_str() {
            TIMESTEP_FIELD => timestep = Some(parse_timestep(&text_of(field).await?)?),
            TIMESTAMP_FIELD => timestamp = Some(parse_timestamp(&text_of(field).await?)?),
            camera if cameras.contains(&camera) => {
                let bytes = field.bytes().await.map_err(multipart_error)?;
                images.insert(name, bytes);
            }
            other => {
                return Err(ApiError::invalid(
                    "unknown_camera",
                    other,
                    format!(
                        "part `{}` is not a camera of this session ({})",
                        truncate_echo(other, MAX_ECHO_CHARS),
                        cameras.join(", ")
                    ),
                ))
            }
        }
    }
    let timestep = timestep.ok_or_else(|| {
        ApiError::invalid(
            "missing_field",
            TIMESTEP_FIELD,
            "the `timestep` field is required",
        )
    })?;
    if images.is_empty() {
        let first = cameras.first().copied().unwrap_or_default();
        return Err(ApiError::invalid(
            "missing_camera",
            first,
            format!(
                "no image part for any camera; a timestep needs at least one of {}",
                cameras.join(", ")
            ),
        ));
    }
    Ok(Timestep {
        timestep,
        timestamp,
        images,
    })
}

fn parse_timestep(text: &str) -> Result<i64, ApiError> {
    text.trim().parse::<i64>().map_err(|_| {
        ApiError::invalid(
            "invalid_field",
            TIMESTEP_FIELD,
            format!(
                "`{}` is not an integer timestep",
                truncate_echo(text, MAX_ECHO_CHARS)
            ),
        )
    })
}

fn parse_timestamp(text: &str) -> Result<f64, ApiError> {
    text.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| {
            ApiError::invalid(
                "invalid_field",
                TIMESTAMP_FIELD,
                format!(
                    "`{}` is not a finite number of seconds",
                    truncate_echo(text, MAX_ECHO_CHARS)
                ),
            )
        })
}

async fn text_of(field: Field<'_>) -> Result<String, ApiError> {
    let name = field.name().unwrap_or_default().to_owned();
    let bytes = field.bytes().await.map_err(multipart_error)?;
    String::from_utf8(bytes.to_vec()).map_err(|_| {
        ApiError::invalid(
            "invalid_field",
            name.as_str(),
            format!(
                "part `{}` is not UTF-8 text",
                truncate_echo(&name, MAX_ECHO_CHARS)
            ),
        )
    })
}

/// The body is already in memory, so any error here is a malformed body.
fn multipart_error(error: MultipartError) -> ApiError {
    ApiError::malformed("invalid_multipart", error.body_text())
}
