//! The router's middleware beside the body deadline (`body_deadline`): bearer tokens for
//! `/v1/...` and each request's span, latency and rejection reason.
use super::auth::{Authenticator, Caller, Refusal};
use super::body::read_limited;
use super::config::ServeConfig;
use super::error::{ApiError, RejectionReason};
use super::metrics::Metrics;
use super::session_registry::Sessions;
use axum::extract::{MatchedPath, Request, State};
use axum::http::{header, HeaderValue};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::sync::Arc;
use std::time::Instant;
use tracing::Instrument;

/// `/v1/...` needs a valid token when auth is on, and a session of another token is
/// answered as if it did not exist (404, so ids of others' sessions leak nothing). Every
/// request gets its [`Caller`] as an extension.
pub async fn require_token(
    State(auth): State<Arc<Authenticator>>,
    State(sessions): State<Arc<Sessions>>,
    State(config): State<Arc<ServeConfig>>,
    mut request: Request,
    next: Next,
) -> Response {
    let path = request.uri().path();
    let guarded = path == "/v1" || path.starts_with("/v1/");
    let caller = if auth.enabled() && guarded {
        match auth.caller(request.headers().get(header::AUTHORIZATION)) {
            Ok(caller) => caller,
            Err(refusal) => return refuse(&config, request, unauthorized(refusal)).await,
        }
    } else {
        Caller { owner: None }
    };
    if let Some(id) = session_id_in(path) {
        if !sessions.reachable_by(id, caller.owner.as_deref()) {
            let answer = ApiError::session_not_found(id).into_response();
            return refuse(&config, request, answer).await;
        }
    }
    request.extensions_mut().insert(caller);
    next.run(request).await
}

/// Reads the body first (within the size limit), as the handlers do, so a client still
/// sending gets the answer rather than a reset connection.
async fn refuse(config: &ServeConfig, request: Request, answer: Response) -> Response {
    let _ = read_limited(request.into_body(), config.max_body_bytes).await;
    answer
}

fn unauthorized(refusal: Refusal) -> Response {
    let (message, challenge) = match refusal {
        Refusal::Missing => (
            "this endpoint needs an `Authorization: Bearer <token>` header",
            r#"Bearer realm="mcmot""#,
        ),
        Refusal::Invalid => (
            "the bearer token is not one this server accepts",
            r#"Bearer realm="mcmot", error="invalid_token""#,
        ),
    };
    let mut response = ApiError::unauthorized(message).into_response();
    response.headers_mut().insert(
        header::WWW_AUTHENTICATE,
        HeaderValue::from_static(challenge),
    );
    response
}

/// A span per request (with the session id), its latency by route and status, and the
/// rejection reason of every error answer.
pub async fn observe(
    State(metrics): State<Arc<Metrics>>,
    request: Request,
    next: Next,
) -> Response {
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
    metrics
        .request_seconds
        .with_label_values(&[route.as_str(), method.as_str(), status.as_str()])
        .observe(elapsed.as_secs_f64());
    if let Some(RejectionReason(reason)) = response.extensions().get::<RejectionReason>() {
        metrics.rejected_requests.with_label_values(&[reason]).inc();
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
