//! `GET /v1/sessions/{id}/snapshot` and `POST /v1/sessions/restore`: a session's whole state
//! as one opaque, versioned body (src/serve/persist/snapshot.rs), and the session made again
//! from it, under its own id, on any server of the same model. This is how a session moves
//! between replicas.
use super::api::SessionInfo;
use super::app::AppState;
use super::auth::Caller;
use super::body::read_limited;
use super::config::ServeConfig;
use super::error::ApiError;
use super::persist::snapshot::{self, MEDIA_TYPE};
use super::session::SessionRecord;
use super::worker::Job;
use axum::body::Body;
use axum::extract::{Extension, Path, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use tokio::sync::oneshot;

pub async fn snapshot(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    state.sessions.touch(&id)?;
    let (reply, answer) = oneshot::channel();
    // Behind the session's queued timesteps: the snapshot holds every one answered before it.
    let job = Job::Snapshot {
        session_id: id,
        reply,
    };
    if state.queue.try_push(job).is_err() {
        return Err(ApiError::queue_full(state.config.retry_after_s));
    }
    let bytes = answer.await.map_err(|_| ApiError::worker_failed())??;
    Ok(([(header::CONTENT_TYPE, MEDIA_TYPE)], bytes).into_response())
}

pub async fn restore(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
    headers: HeaderMap,
    body: Body,
) -> Result<(StatusCode, Json<SessionInfo>), ApiError> {
    let body = read_limited(body, state.config.max_body_bytes).await?;
    let content_type = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok());
    let is_snapshot = content_type
        .and_then(|v| v.split(';').next())
        .is_some_and(|v| v.trim().eq_ignore_ascii_case(MEDIA_TYPE));
    if !is_snapshot {
        return Err(ApiError::unsupported_media_type(MEDIA_TYPE, content_type));
    }
    let mut session = snapshot::decode(&body, state.worker.model_identity)?;
    within_limits(&session.record, &state.config)?;
    // With auth on, whoever holds the snapshot and restores it owns the session from now on.
    session.record.owner = caller.owner;
    let id = session.record.id.clone();
    if state.sessions.record(&id).is_some() {
        return Err(session_exists(&id));
    }
    let reservation = state.sessions.reserve()?;
    let (reply, answer) = oneshot::channel();
    let job = Job::Restore {
        state: Box::new(session),
        reservation,
        reply,
    };
    if state.queue.try_push(job).is_err() {
        return Err(ApiError::queue_full(state.config.retry_after_s));
    }
    answer.await.map_err(|_| ApiError::worker_failed())??;
    Ok((StatusCode::CREATED, Json(state.sessions.info(&id)?)))
}

/// A checksum is no signature: a snapshot from a client gets the limits a new session gets.
fn within_limits(record: &SessionRecord, limits: &ServeConfig) -> Result<(), ApiError> {
    let refuse = |code, message: String| Err(ApiError::invalid(code, "body", message));
    if record.cameras.len() > limits.max_cameras {
        return refuse(
            "too_many_cameras",
            format!(
                "the snapshot's session has {} cameras; this service takes at most {} \
                 (`max_cameras`)",
                record.cameras.len(),
                limits.max_cameras
            ),
        );
    }
    if let Some(camera) = record
        .cameras
        .iter()
        .find(|c| u64::from(c.width) * u64::from(c.height) > limits.max_image_pixels)
    {
        return refuse(
            "image_too_large",
            format!(
                "the snapshot's camera {} is {}x{}; this service takes at most {} pixels \
                 (`max_image_pixels`)",
                camera.name, camera.width, camera.height, limits.max_image_pixels
            ),
        );
    }
    let area = record.area;
    let side = (area.xmax - area.xmin).max(area.ymax - area.ymin);
    if !(side.is_finite() && side <= limits.max_area_m) {
        return refuse(
            "area_too_large",
            format!(
                "the snapshot's area's longer side is {side} m; this service takes at most {} m \
                 (`max_area_m`)",
                limits.max_area_m
            ),
        );
    }
    Ok(())
}

/// 409: a restore never replaces a session that is open.
pub fn session_exists(id: &str) -> ApiError {
    ApiError::new(
        StatusCode::CONFLICT,
        "session_exists",
        format!("a session `{id}` is open here already; delete it first to replace it"),
    )
    .with_field("session_id")
}
