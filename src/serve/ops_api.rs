//! Operations endpoints: health, readiness, metrics, the API contract, the scene catalog.
use super::api::{Health, Readiness, SceneList};
use super::app::AppState;
use super::error::ApiError;
use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::IntoResponse;
use axum::Json;
use std::sync::atomic::Ordering;

/// The contract this server answers to, compiled in so it always matches the binary.
pub const OPENAPI_YAML: &str = include_str!("../../api/openapi.yaml");

/// The process is up and its model worker is running (a dead worker means restart me).
pub async fn healthz(State(state): State<AppState>) -> Result<Json<Health>, ApiError> {
    if !state.worker.is_alive() {
        return Err(ApiError::worker_unavailable().with_field("worker"));
    }
    Ok(Json(Health {
        status: "ok".into(),
    }))
}

/// The model is loaded, its worker is running, and the server is not draining.
pub async fn readyz(State(state): State<AppState>) -> Result<Json<Readiness>, ApiError> {
    if !state.worker.is_alive() {
        return Err(ApiError::worker_unavailable().with_field("worker"));
    }
    if state.draining.load(Ordering::SeqCst) {
        return Err(ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "draining",
            "the server is shutting down: it answers the requests in flight, and takes no new ones",
        ));
    }
    Ok(Json(Readiness {
        status: "ready".into(),
        model: state.worker.model_name.clone(),
        worker_alive: true,
    }))
}

pub async fn metrics(State(state): State<AppState>) -> impl IntoResponse {
    (
        StatusCode::OK,
        [(
            header::CONTENT_TYPE,
            "text/plain; version=0.0.4; charset=utf-8",
        )],
        state.metrics.render(),
    )
}

pub async fn openapi() -> impl IntoResponse {
    (
        StatusCode::OK,
        [(header::CONTENT_TYPE, "application/yaml")],
        OPENAPI_YAML,
    )
}

pub async fn scenes(State(state): State<AppState>) -> Json<SceneList> {
    Json(SceneList {
        scenes: state.catalog.infos(),
    })
}
