//! `GET /v1/sessions/{id}/snapshot` and `POST /v1/sessions/restore`: a session's whole state
//! as one opaque, versioned body (src/serve/persist/snapshot.rs), and the session made again
//! from it, under its own id, on any server of the same model. This is how a session moves
//! between replicas.
use crate::serve::auth::Caller;
use crate::serve::body::{read_limited, require_content_type};
use crate::serve::config::ServeConfig;
use crate::serve::dispatch::Dispatcher;
use crate::serve::error::ApiError;
use crate::serve::limits::SessionLimits;
use crate::serve::persist::snapshot::{self, MEDIA_TYPE};
use crate::serve::session_geometry::check_restored_cameras;
use crate::serve::session_key::{chosen_session_id, SessionKey, SESSION_ID_HEADER};
use crate::serve::session_registry::{SessionRecord, Sessions};
use crate::serve::wire::SessionInfo;
use crate::serve::worker::{Job, WorkerStatus};
use axum::body::Body;
use axum::extract::{Extension, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use std::sync::Arc;

pub async fn snapshot(
    State(sessions): State<Arc<Sessions>>,
    State(worker): State<Arc<Dispatcher>>,
    Extension(SessionKey(key)): Extension<SessionKey>,
) -> Result<Response, ApiError> {
    sessions.touch(&key)?;
    // Behind the session's queued timesteps: the snapshot holds every one answered before it.
    let bytes = worker.ask(|reply| Job::Snapshot { key, reply }).await?;
    Ok(([(header::CONTENT_TYPE, MEDIA_TYPE)], bytes).into_response())
}

pub async fn restore(
    State(config): State<Arc<ServeConfig>>,
    State(status): State<Arc<WorkerStatus>>,
    State(sessions): State<Arc<Sessions>>,
    State(worker): State<Arc<Dispatcher>>,
    Extension(caller): Extension<Caller>,
    headers: HeaderMap,
    body: Body,
) -> Result<(StatusCode, Json<SessionInfo>), ApiError> {
    let body = read_limited(body, config.max_body_bytes).await?;
    require_content_type(&headers, MEDIA_TYPE)?;
    let mut session = snapshot::decode(&body, &status.snapshot_seal)?;
    within_limits(&session.record, &SessionLimits::of(&config))?;
    // With auth on, whoever holds the snapshot and restores it owns the session from now on.
    session.record.owner = caller.owner;
    let id = session.record.id.clone();
    if chosen_session_id(None, &headers)?.is_some_and(|chosen| chosen != id) {
        return Err(ApiError::invalid(
            "invalid_session_id",
            SESSION_ID_HEADER,
            format!("the snapshot holds session `{id}`, not the one the header names"),
        ));
    }
    let key = session.record.key();
    if sessions.version(&key).is_some() {
        return Err(ApiError::session_exists(&id));
    }
    let reservation = sessions.reserve()?;
    worker
        .ask(|reply| Job::Restore {
            state: Box::new(session),
            reservation,
            reply,
        })
        .await?;
    Ok((StatusCode::CREATED, Json(sessions.info(&key)?)))
}

/// Even a signed snapshot is a client's input (the key may have leaked, or a replica have
/// other limits): it gets the limits a new session gets.
fn within_limits(record: &SessionRecord, limits: &SessionLimits) -> Result<(), ApiError> {
    let refuse = |code, message: String| Err(ApiError::invalid(code, "body", message));
    if limits.too_many_cameras(record.cameras.len()) {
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
        .find(|c| limits.excess_pixels(c.width, c.height).is_some())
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
    check_restored_cameras(&record.cameras, limits)?;
    if let Some(side) = limits.excess_side(&record.area) {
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
