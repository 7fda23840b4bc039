//! The router, built in one function, and the state its handlers and middleware take parts
//! of: each extracts only the substate it needs (`FromRef`), so none of them knows this file.
use super::auth::Authenticator;
use super::config::ServeConfig;
use super::decode_pool::DecodePool;
use super::dispatch::Dispatcher;
use super::error::ApiError;
use super::event_streams::EventStreams;
use super::handlers::ops::Draining;
use super::handlers::{events, frames, ops, sessions, snapshot};
use super::metrics::Metrics;
use super::scenes::SceneCatalog;
use super::session_registry::Sessions;
use super::store_sync::StoreSync;
use super::worker::WorkerStatus;
use super::{body_deadline, middleware, viewer};
use axum::extract::{DefaultBodyLimit, FromRef};
use axum::http::StatusCode;
use axum::routing::{get, post};
use axum::Router;
use std::sync::Arc;

#[derive(Clone)]
pub struct AppState {
    pub config: Arc<ServeConfig>,
    pub catalog: Arc<SceneCatalog>,
    /// The public record of every open session.
    pub sessions: Arc<Sessions>,
    /// Jobs to the model worker, and their answers.
    pub worker: Arc<Dispatcher>,
    /// The shared session store, if there is one.
    pub store_sync: Arc<StoreSync>,
    pub worker_status: Arc<WorkerStatus>,
    /// Permits to decode a request's images (`max_concurrent_decodes`).
    pub decoders: Arc<DecodePool>,
    pub metrics: Arc<Metrics>,
    pub draining: Draining,
    /// The digests of `auth_tokens`.
    pub auth: Arc<Authenticator>,
    /// Open event streams (`max_event_streams_per_session`, `max_event_streams`).
    pub event_streams: Arc<EventStreams>,
}

/// `impl FromRef<AppState> for $substate`, each from its field.
macro_rules! substates {
    ($($field:ident: $substate:ty),* $(,)?) => {$(
        impl FromRef<AppState> for $substate {
            fn from_ref(state: &AppState) -> Self {
                state.$field.clone()
            }
        }
    )*};
}

substates! {
    config: Arc<ServeConfig>,
    catalog: Arc<SceneCatalog>,
    sessions: Arc<Sessions>,
    worker: Arc<Dispatcher>,
    store_sync: Arc<StoreSync>,
    worker_status: Arc<WorkerStatus>,
    decoders: Arc<DecodePool>,
    metrics: Arc<Metrics>,
    draining: Draining,
    auth: Arc<Authenticator>,
    event_streams: Arc<EventStreams>,
}

pub fn router(state: AppState) -> Router {
    let body_limit = state.config.max_body_bytes;
    Router::new()
        .route("/v1/sessions", post(sessions::create).get(sessions::list))
        .route(
            "/v1/sessions/{id}",
            get(sessions::info).delete(sessions::delete),
        )
        .route("/v1/sessions/{id}/frames", post(frames::post_frames))
        .route("/v1/sessions/{id}/tracks", get(sessions::tracks))
        .route("/v1/sessions/{id}/events", get(events::events))
        .route("/v1/sessions/{id}/snapshot", get(snapshot::snapshot))
        .route("/v1/sessions/restore", post(snapshot::restore))
        .route("/v1/scenes", get(ops::scenes))
        .route("/healthz", get(ops::healthz))
        .route("/readyz", get(ops::readyz))
        .route("/metrics", get(ops::metrics))
        .route("/openapi.yaml", get(ops::openapi))
        .route("/viewer", get(viewer::page))
        .route("/viewer/viewer.js", get(viewer::script))
        .route("/viewer/viewer.css", get(viewer::style))
        .fallback(unknown_route)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(DefaultBodyLimit::max(body_limit))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            middleware::sync_session,
        ))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            middleware::require_token,
        ))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            body_deadline::enforce,
        ))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            middleware::observe,
        ))
        .with_state(state)
}

async fn unknown_route() -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        "not_found",
        "no such endpoint; see GET /openapi.yaml",
    )
}

async fn method_not_allowed() -> ApiError {
    ApiError::new(
        StatusCode::METHOD_NOT_ALLOWED,
        "method_not_allowed",
        "this endpoint does not take that method; see GET /openapi.yaml",
    )
}
