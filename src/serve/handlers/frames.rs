//! `POST /v1/sessions/{id}/frames`: one synchronized timestep (`frames_form`). Everything about
//! the request is checked before the worker sees it; the worker checks the order of timesteps.
use super::frames_form::read_form;
use crate::geometry::Camera;
use crate::serve::body::{read_limited, require_content_type};
use crate::serve::config::ServeConfig;
use crate::serve::decode_pool::DecodePool;
use crate::serve::dispatch::Dispatcher;
use crate::serve::error::ApiError;
use crate::serve::session_key::{public_id, SessionKey};
use crate::serve::session_registry::Sessions;
use crate::serve::store_sync::StoreSync;
use crate::serve::wire::{FrameAnswer, TimestepEvent};
use crate::serve::worker::{Job, StepJob};
use axum::extract::{Extension, Request, State};
use axum::Json;
use std::sync::Arc;

pub async fn post_frames(
    State(config): State<Arc<ServeConfig>>,
    State(sessions): State<Arc<Sessions>>,
    State(worker): State<Arc<Dispatcher>>,
    State(decoders): State<Arc<DecodePool>>,
    State(store_sync): State<Arc<StoreSync>>,
    Extension(SessionKey(key)): Extension<SessionKey>,
    request: Request,
) -> Result<Json<FrameAnswer>, ApiError> {
    // The whole body is read before any check, so an early rejection never closes the
    // connection on a client that is still sending.
    let (parts, body) = request.into_parts();
    let body = read_limited(body, config.max_body_bytes).await?;
    let cameras = sessions.touch(&key)?;
    require_content_type(&parts.headers, "multipart/form-data")?;
    let mut form = read_form(parts, body, &cameras).await?;
    // Only replicas sharing a store see a timestep answered whose answer was lost: the
    // replica that answered it died before the answer went out.
    let request_digest = if store_sync.is_shared() {
        let digest = form.digest();
        if let Some(answer) = sessions.answered_before(&key, form.timestep, &digest) {
            return Ok(Json(answer));
        }
        digest
    } else {
        String::new()
    };
    let (present, images): (Vec<usize>, Vec<_>) =
        form.images_in_order(&cameras).into_iter().unzip();
    let sent: Vec<Camera> = present.iter().map(|&i| cameras[i].clone()).collect();
    let cameras_used: Vec<String> = sent.iter().map(|c| c.name.clone()).collect();
    let missing_cameras = sent.len() < cameras.len();
    // Decoding is the costly part of a request; skip it when the worker could not take the job.
    worker.refuse_if_full()?;
    let with_frames = sessions.frames_wanted(&key);
    let decoded = decoders.decode(Arc::new(sent), images, with_frames).await?;
    let answer = worker
        .ask(|reply| {
            Job::Step(StepJob {
                key: key.clone(),
                request_digest,
                timestep: form.timestep,
                timestamp: form.timestamp,
                cameras: present,
                cameras_used,
                missing_cameras,
                images: decoded.timestep.input,
                decode_ms: decoded.elapsed.as_secs_f64() * 1e3,
                reply,
            })
        })
        .await?;
    sessions.broadcast(
        &key,
        &TimestepEvent {
            session_id: public_id(&key).to_owned(),
            timestep: Some(answer.timestep),
            timestamp: answer.timestamp,
            cameras_used: answer.cameras_used.clone(),
            tracks: answer.tracks.clone(),
            frames: decoded.timestep.frames,
        },
    );
    Ok(Json(answer))
}
