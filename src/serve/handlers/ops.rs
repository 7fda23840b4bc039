//! Operations endpoints: health, readiness, metrics, the API contract, the scene catalog.
use crate::serve::error::ApiError;
use crate::serve::metrics::Metrics;
use crate::serve::scenes::SceneCatalog;
use crate::serve::wire::{Health, Readiness, SceneList};
use crate::serve::worker::WorkerStatus;
use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::IntoResponse;
use axum::Json;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The contract this server answers to, compiled in so it always matches the binary.
pub const OPENAPI_YAML: &str = include_str!("../../../api/openapi.yaml");

/// Set on SIGINT/SIGTERM: `/readyz` answers 503 so that no new traffic is routed here.
#[derive(Debug, Clone, Default)]
pub struct Draining(Arc<AtomicBool>);

impl Draining {
    pub fn start(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    pub fn started(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

/// The process is up and its model worker is running (a dead worker means restart me).
pub async fn healthz(State(worker): State<Arc<WorkerStatus>>) -> Result<Json<Health>, ApiError> {
    if !worker.is_alive() {
        return Err(ApiError::worker_unavailable().with_field("worker"));
    }
    Ok(Json(Health {
        status: "ok".into(),
    }))
}

/// The model is loaded, its worker is running, and the server is not draining.
pub async fn readyz(
    State(worker): State<Arc<WorkerStatus>>,
    State(draining): State<Draining>,
) -> Result<Json<Readiness>, ApiError> {
    if !worker.is_alive() {
        return Err(ApiError::worker_unavailable().with_field("worker"));
    }
    if draining.started() {
        return Err(ApiError::draining(
            "the server is shutting down: it answers the requests in flight, and takes no new ones",
        ));
    }
    Ok(Json(Readiness {
        status: "ready".into(),
        model: worker.model_name.clone(),
        worker_alive: true,
    }))
}

pub async fn metrics(State(metrics): State<Arc<Metrics>>) -> impl IntoResponse {
    (
        StatusCode::OK,
        [(
            header::CONTENT_TYPE,
            "text/plain; version=0.0.4; charset=utf-8",
        )],
        metrics.render(),
    )
}

pub async fn openapi() -> impl IntoResponse {
    (
        StatusCode::OK,
        [(header::CONTENT_TYPE, "application/yaml")],
        OPENAPI_YAML,
    )
}

pub async fn scenes(State(catalog): State<Arc<SceneCatalog>>) -> Json<SceneList> {
    Json(SceneList {
        scenes: catalog.infos(),
    })
}
