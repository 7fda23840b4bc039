//! `POST /v1/sessions/{id}/frames`: one synchronized timestep, as multipart with one image
//! part per camera id and a `timestep` field. Everything about the request is checked before
//! the worker sees it; the worker checks the order of timesteps.
use super::api::{FrameAnswer, TimestepEvent};
use super::app::AppState;
use super::body::read_limited;
use super::decode::{decode_timestep, DecodeLimits};
use super::error::ApiError;
use super::worker::{Job, StepJob};
use axum::body::{Body, Bytes};
use axum::extract::multipart::{Field, MultipartError};
use axum::extract::{FromRequest, Multipart, Path, Request, State};
use axum::http::header;
use axum::Json;
use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;
use tokio::sync::oneshot;

pub const TIMESTEP_FIELD: &str = "timestep";
pub const TIMESTAMP_FIELD: &str = "timestamp";
/// Part names that can never be camera ids.
pub const RESERVED_PARTS: [&str; 2] = [TIMESTEP_FIELD, TIMESTAMP_FIELD];

/// One timestep's parts, as read from the form; public for tests/parsers_proptest.rs.
pub struct Timestep {
    pub timestep: i64,
    pub timestamp: Option<f64>,
    pub images: HashMap<String, Bytes>,
}

pub async fn post_frames(
    State(state): State<AppState>,
    Path(id): Path<String>,
    request: Request,
) -> Result<Json<FrameAnswer>, ApiError> {
    // The whole body is read before any check, so an early rejection never closes the
    // connection on a client that is still sending.
    let (parts, body) = request.into_parts();
    let body = read_limited(body, state.config.max_body_bytes).await?;
    let cameras = state.sessions.touch(&id)?;
    let content_type = parts
        .headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok());
    let is_multipart = content_type
        .and_then(|v| v.split(';').next())
        .is_some_and(|v| v.trim().eq_ignore_ascii_case("multipart/form-data"));
    if !is_multipart {
        return Err(ApiError::unsupported_media_type(
            "multipart/form-data",
            content_type,
        ));
    }
    // The parts keep the router's body limit, which the multipart reader honours.
    let request = Request::from_parts(parts, Body::from(body));
    let multipart = Multipart::from_request(request, &())
        .await
        .map_err(|e| ApiError::malformed("invalid_multipart", e.body_text()))?;
    let camera_ids: Vec<&str> = cameras.iter().map(|c| c.name.as_str()).collect();
    let Timestep {
        timestep,
        timestamp,
        mut images,
    } = read_parts(multipart, &camera_ids).await?;
    let ordered: Vec<Bytes> = cameras
        .iter()
        .map(|c| {
            images
                .remove(&c.name)
                .expect("read_parts checked every camera is present")
        })
        .collect();

    // Decoding is the costly part of a request; skip it when the worker could not take the job.
    if state.queue.is_full() {
        return Err(ApiError::queue_full(state.config.retry_after_s));
    }
    // Decoding holds a request's pixels in memory: only so many requests decode at once.
    let Ok(decode_permit) = Arc::clone(&state.decodes).try_acquire_owned() else {
        return Err(ApiError::busy_decoding(state.config.retry_after_s));
    };
    let policy = state.config.image_size_policy;
    let model_size = state.worker.model_image_size;
    let limits = DecodeLimits {
        max_image_pixels: state.config.max_image_pixels,
        max_request_pixels: state.config.max_request_pixels,
    };
    let decode_cameras = cameras.clone();
    let with_frames = state.sessions.frames_wanted(&id);
    let start = Instant::now();
    let decoded = tokio::task::spawn_blocking(move || {
        let _permit = decode_permit;
        decode_timestep(
            &decode_cameras,
            &ordered,
            policy,
            model_size,
            limits,
            with_frames,
        )
    })
    .await
    .map_err(|e| ApiError::internal(format!("image decoding stopped: {e}")))??;
    let decode_elapsed = start.elapsed();
    state
        .metrics
        .decode_seconds
        .observe(decode_elapsed.as_secs_f64());

    let (reply, answer) = oneshot::channel();
    let job = Job::Step(StepJob {
        session_id: id.clone(),
        timestep,
        timestamp,
        images: decoded.input,
        decode_ms: decode_elapsed.as_secs_f64() * 1e3,
        reply,
    });
    if state.queue.try_push(job).is_err() {
        return Err(ApiError::queue_full(state.config.retry_after_s));
    }
    let answer = answer.await.map_err(|_| ApiError::worker_failed())??;
    state.sessions.broadcast(&TimestepEvent {
        session_id: id,
        timestep: Some(answer.timestep),
        timestamp: answer.timestamp,
        tracks: answer.tracks.clone(),
        frames: decoded.frames,
    });
    Ok(Json(answer))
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
                format!("part `{name}` appears twice"),
            ));
        }
        match name.as_str() {
            TIMESTEP_FIELD => {
                let text = text_of(field).await?;
                let value = text.trim().parse::<i64>().map_err(|_| {
                    ApiError::invalid(
                        "invalid_field",
                        TIMESTEP_FIELD,
                        format!("`{text}` is not an integer timestep"),
                    )
                })?;
                timestep = Some(value);
            }
            TIMESTAMP_FIELD => {
                let text = text_of(field).await?;
                let value = text
                    .trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        ApiError::invalid(
                            "invalid_field",
                            TIMESTAMP_FIELD,
                            format!("`{text}` is not a finite number of seconds"),
                        )
                    })?;
                timestamp = Some(value);
            }
            camera if cameras.contains(&camera) => {
                let bytes = field.bytes().await.map_err(multipart_error)?;
                images.insert(name, bytes);
            }
            other => {
                return Err(ApiError::invalid(
                    "unknown_camera",
                    other,
                    format!(
                        "part `{other}` is not a camera of this session ({})",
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
    if let Some(missing) = cameras.iter().find(|c| !images.contains_key(**c)) {
        return Err(ApiError::invalid(
            "missing_camera",
            *missing,
            format!("no image part for camera `{missing}`; every camera of the session needs one"),
        ));
    }
    Ok(Timestep {
        timestep,
        timestamp,
        images,
    })
}

async fn text_of(field: Field<'_>) -> Result<String, ApiError> {
    let name = field.name().unwrap_or_default().to_owned();
    let bytes = field.bytes().await.map_err(multipart_error)?;
    String::from_utf8(bytes.to_vec()).map_err(|_| {
        ApiError::invalid(
            "invalid_field",
            name.as_str(),
            format!("part `{name}` is not UTF-8 text"),
        )
    })
}

/// The body is already in memory, so any error here is a malformed body.
fn multipart_error(error: MultipartError) -> ApiError {
    ApiError::malformed("invalid_multipart", error.body_text())
}
