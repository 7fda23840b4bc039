//! `/v1/sessions`: open, list, read, close sessions, and read a session's tracks.
use crate::serve::auth::Caller;
use crate::serve::body::{read_limited, require_content_type};
use crate::serve::config::ServeConfig;
use crate::serve::dispatch::Dispatcher;
use crate::serve::error::ApiError;
use crate::serve::scenes::SceneCatalog;
use crate::serve::session_geometry::resolve;
use crate::serve::session_key::{chosen_session_id, new_session_id, session_key, SessionKey};
use crate::serve::session_registry::{SessionRecord, Sessions};
use crate::serve::wire::{CreateSession, SessionInfo, SessionList, TrackState};
use crate::serve::worker::Job;
use axum::body::Body;
use axum::extract::{Extension, State};
use axum::http::{HeaderMap, StatusCode};
use axum::Json;
use std::sync::Arc;

pub async fn create(
    State(config): State<Arc<ServeConfig>>,
    State(catalog): State<Arc<SceneCatalog>>,
    State(sessions): State<Arc<Sessions>>,
    State(worker): State<Arc<Dispatcher>>,
    Extension(caller): Extension<Caller>,
    headers: HeaderMap,
    body: Body,
) -> Result<(StatusCode, Json<SessionInfo>), ApiError> {
    let body = read_limited(body, config.max_body_bytes).await?;
    let request = parse_json_body(&headers, &body)?;
    let id = chosen_session_id(request.session_id.as_deref(), &headers)?;
    let viewer_frames = request.viewer_frames;
    if viewer_frames && !config.viewer_frames {
        return Err(ApiError::invalid(
            "viewer_frames_disabled",
            "viewer_frames",
            "this server sends no camera frames to viewers (serve config `viewer_frames`)",
        ));
    }
    let geometry = resolve(request, &catalog, &config)?;
    let id = id.unwrap_or_else(new_session_id);
    let key = session_key(caller.owner.as_deref(), &id);
    if sessions.version(&key).is_some() {
        return Err(ApiError::session_exists(&id));
    }
    let reservation = sessions.reserve()?;
    let mut record = SessionRecord::new(id, geometry.scene, geometry.cameras, geometry.area);
    record.viewer_frames = viewer_frames;
    record.owner = caller.owner;
    worker
        .ask(|reply| Job::Open {
            record: Box::new(record),
            reservation,
            reply,
        })
        .await?;
    Ok((StatusCode::CREATED, Json(sessions.info(&key)?)))
}

/// A JSON body, with 415 for another content type, 400 for bad syntax and 422 naming the path
/// of a field with a wrong value.
pub fn parse_json_body(headers: &HeaderMap, body: &[u8]) -> Result<CreateSession, ApiError> {
    require_content_type(headers, "application/json")?;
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
    State(sessions): State<Arc<Sessions>>,
    Extension(caller): Extension<Caller>,
) -> Json<SessionList> {
    Json(SessionList {
        sessions: sessions.list(caller.owner.as_deref()),
    })
}

pub async fn info(
    State(sessions): State<Arc<Sessions>>,
    Extension(SessionKey(key)): Extension<SessionKey>,
) -> Result<Json<SessionInfo>, ApiError> {
    Ok(Json(sessions.info(&key)?))
}

pub async fn tracks(
    State(sessions): State<Arc<Sessions>>,
    Extension(SessionKey(key)): Extension<SessionKey>,
) -> Result<Json<TrackState>, ApiError> {
    Ok(Json(sessions.tracks(&key)?))
}

/// The saved state goes first (behind the session's queued timesteps): if it cannot, the
/// session stays open and the answer is an error, so a deleted session never comes back.
pub async fn delete(
    State(sessions): State<Arc<Sessions>>,
    State(worker): State<Arc<Dispatcher>>,
    Extension(SessionKey(key)): Extension<SessionKey>,
) -> Result<StatusCode, ApiError> {
    sessions.touch(&key)?;
    worker
        .ask_control(|reply| Job::Delete {
            key: key.clone(),
            reply,
        })
        .await?;
    sessions.remove(&key);
    Ok(StatusCode::NO_CONTENT)
}
