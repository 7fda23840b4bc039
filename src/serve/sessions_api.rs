//! `/v1/sessions`: open, list, read, close sessions, and read a session's tracks.
use super::api::{CreateSession, SessionInfo, SessionList, TrackState};
use super::app::AppState;
use super::auth::Caller;
use super::body::read_limited;
use super::error::ApiError;
use super::session::{new_session_id, SessionRecord};
use super::session_request::resolve;
use super::worker::Job;
use axum::body::Body;
use axum::extract::{Extension, Path, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::Json;
use tokio::sync::oneshot;

pub async fn create(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
    headers: HeaderMap,
    body: Body,
) -> Result<(StatusCode, Json<SessionInfo>), ApiError> {
    let body = read_limited(body, state.config.max_body_bytes).await?;
    let request = parse_json_body(&headers, &body)?;
    let viewer_frames = request.viewer_frames;
    if viewer_frames && !state.config.viewer_frames {
        return Err(ApiError::invalid(
            "viewer_frames_disabled",
            "viewer_frames",
            "this server sends no camera frames to viewers (serve config `viewer_frames`)",
        ));
    }
    let geometry = resolve(request, &state.catalog, &state.config)?;
    let reservation = state.sessions.reserve()?;
    let mut record = SessionRecord::new(
        new_session_id(),
        geometry.scene,
        geometry.cameras,
        geometry.area,
    );
    record.viewer_frames = viewer_frames;
    record.owner = caller.owner;
    let id = record.id.clone();
    let a = geometry.area;
    let (reply, answer) = oneshot::channel();
    let job = Job::Open {
        record,
        area: [a.xmin, a.xmax, a.ymin, a.ymax],
        reservation,
        reply,
    };
    if state.queue.try_push(job).is_err() {
        return Err(ApiError::queue_full(state.config.retry_after_s));
    }
    answer.await.map_err(|_| ApiError::worker_failed())??;
    Ok((StatusCode::CREATED, Json(state.sessions.info(&id)?)))
}

/// A JSON body, with 415 for another content type, 400 for bad syntax and 422 naming the path
/// of a field with a wrong value.
pub fn parse_json_body(headers: &HeaderMap, body: &[u8]) -> Result<CreateSession, ApiError> {
    let content_type = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok());
    let is_json = content_type
        .and_then(|v| v.split(';').next())
        .is_some_and(|v| v.trim().eq_ignore_ascii_case("application/json"));
    if !is_json {
        return Err(ApiError::unsupported_media_type(
            "application/json",
            content_type,
        ));
    }
    if body.is_empty() {
        return Err(ApiError::malformed(
            "invalid_json",
            "the body is empty; expected a JSON object",
        ));
    }
    let mut deserializer = serde_json::Deserializer::from_slice(body);
    let request = serde_path_to_error::deserialize(&mut deserializer).map_err(|err| {
        let path = err.path().to_string();
        let inner = err.into_inner();
        match inner.classify() {
            serde_json::error::Category::Data => {
                ApiError::invalid("invalid_field", path, inner.to_string())
            }
            _ => invalid_json(&inner),
        }
    })?;
    deserializer.end().map_err(|e| invalid_json(&e))?;
    Ok(request)
}

fn invalid_json(error: &serde_json::Error) -> ApiError {
    ApiError::malformed(
        "invalid_json",
        format!("the body is not valid JSON: {error}"),
    )
}

pub async fn list(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
) -> Json<SessionList> {
    Json(SessionList {
        sessions: state.sessions.list(caller.owner.as_deref()),
    })
}

pub async fn info(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<SessionInfo>, ApiError> {
    Ok(Json(state.sessions.info(&id)?))
}

pub async fn tracks(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<TrackState>, ApiError> {
    Ok(Json(state.sessions.tracks(&id)?))
}

pub async fn delete(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<StatusCode, ApiError> {
    if !state.sessions.remove(&id) {
        return Err(ApiError::session_not_found(&id));
    }
    state.queue.push_control(Job::Close { session_id: id });
    Ok(StatusCode::NO_CONTENT)
}
