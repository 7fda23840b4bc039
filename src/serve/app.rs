//! The router, built in one function, and the state every handler gets explicitly.
use super::auth::{self, Authenticator};
use super::config::ServeConfig;
use super::error::{ApiError, RejectionReason};
use super::metrics::Metrics;
use super::queue::JobQueue;
use super::scenes::SceneCatalog;
use super::session::Sessions;
use super::worker::{Job, WorkerStatus};
use super::{body_deadline, events_api, frames_api, ops_api, sessions_api, snapshot_api, viewer};
use axum::extract::{DefaultBodyLimit, MatchedPath, Request, State};
use axum::http::StatusCode;
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::Router;
use std::sync::Arc;
use std::time::Instant;
use tracing::Instrument;

pub struct Shared {
    pub config: ServeConfig,
    pub catalog: SceneCatalog,
    pub sessions: Arc<Sessions>,
    pub queue: Arc<JobQueue<Job>>,
    pub worker: WorkerStatus,
    pub metrics: Arc<Metrics>,
    /// Permits to decode a request's images (`max_concurrent_decodes`).
    pub decodes: Arc<tokio::sync::Semaphore>,
    /// Set on SIGINT/SIGTERM: `/readyz` answers 503 so that no new traffic is routed here.
    pub draining: Arc<std::sync::atomic::AtomicBool>,
    /// The digests of `auth_tokens`.
    pub auth: Authenticator,
}

pub type AppState = Arc<Shared>;

pub fn router(state: AppState) -> Router {
    let body_limit = state.config.max_body_bytes;
    Router::new()
        .route(
            "/v1/sessions",
            post(sessions_api::create).get(sessions_api::list),
        )
        .route(
            "/v1/sessions/{id}",
            get(sessions_api::info).delete(sessions_api::delete),
        )
        .route("/v1/sessions/{id}/frames", post(frames_api::post_frames))
        .route("/v1/sessions/{id}/tracks", get(sessions_api::tracks))
        .route("/v1/sessions/{id}/events", get(events_api::events))
        .route("/v1/sessions/{id}/snapshot", get(snapshot_api::snapshot))
        .route("/v1/sessions/restore", post(snapshot_api::restore))
        .route("/v1/scenes", get(ops_api::scenes))
        .route("/healthz", get(ops_api::healthz))
        .route("/readyz", get(ops_api::readyz))
        .route("/metrics", get(ops_api::metrics))
        .route("/openapi.yaml", get(ops_api::openapi))
        .route("/viewer", get(viewer::page))
        .route("/viewer/viewer.js", get(viewer::script))
        .route("/viewer/viewer.css", get(viewer::style))
        .fallback(unknown_route)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(DefaultBodyLimit::max(body_limit))
        .layer(middleware::from_fn_with_state(
            state.clone(),
            auth::require_token,
        ))
        .layer(middleware::from_fn_with_state(
            state.clone(),
            body_deadline::enforce,
        ))
        .layer(middleware::from_fn_with_state(state.clone(), observe))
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

/// A span per request (with the session id), its latency by route and status, and the
/// rejection reason of every error answer.
async fn observe(State(state): State<AppState>, request: Request, next: Next) -> Response {
    let route = request
        .extensions()
        .get::<MatchedPath>()
        .map_or("unmatched", |p| p.as_str())
        .to_owned();
    let method = request.method().to_string();
    let session_id = session_id_in(request.uri().path())
        .unwrap_or_default()
        .to_owned();
    let span = tracing::info_span!("request", %method, %route, session_id = %session_id);
    let start = Instant::now();
    let response = next.run(request).instrument(span.clone()).await;
    let elapsed = start.elapsed();
    let status = response.status();
    state
        .metrics
        .request_seconds
        .with_label_values(&[route.as_str(), method.as_str(), status.as_str()])
        .observe(elapsed.as_secs_f64());
    if let Some(RejectionReason(reason)) = response.extensions().get::<RejectionReason>() {
        state
            .metrics
            .rejected_requests
            .with_label_values(&[reason])
            .inc();
    }
    span.in_scope(|| {
        tracing::info!(
            status = status.as_u16(),
            latency_ms = elapsed.as_secs_f64() * 1e3,
            "answered"
        )
    });
    response.into_response()
}

pub fn session_id_in(path: &str) -> Option<&str> {
    path.strip_prefix("/v1/sessions/")?
        .split('/')
        .next()
        .filter(|id| !id.is_empty())
}
