//! The router's middleware beside the body deadline (`body_deadline`): bearer tokens for
//! `/v1/...` and each request's span, latency and rejection reason.
use super::auth::{Authenticator, Caller, Refusal};
use super::body::read_limited;
use super::config::ServeConfig;
use super::error::{ApiError, RejectionReason};
use super::metrics::Metrics;
use super::session_key::{session_key, SessionKey};
use super::store_sync::StoreSync;
use axum::extract::{MatchedPath, Request, State};
use axum::http::{header, HeaderValue};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::sync::Arc;
use std::time::Instant;
use tracing::Instrument;

/// `/v1/...` needs a valid token when auth is on. Every request gets its [`Caller`] as an
/// extension, and one whose path names a session the [`SessionKey`] of that id in the
/// caller's namespace: another token's session of the same id is never reached, and is not
/// told apart from no session at all.
pub async fn require_token(
    State(auth): State<Arc<Authenticator>>,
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
        let key = SessionKey(session_key(caller.owner.as_deref(), id));
        request.extensions_mut().insert(key);
    }
    request.extensions_mut().insert(caller);
    next.run(request).await
}

/// With a `state_store`, a request about a session is answered from the store's newest state
/// of it: one this replica does not hold, or holds stale, is loaded first.
pub async fn sync_session(
    State(store_sync): State<Arc<StoreSync>>,
    State(config): State<Arc<ServeConfig>>,
    request: Request,
    next: Next,
) -> Response {
    if let Some(SessionKey(key)) = request.extensions().get::<SessionKey>() {
        if let Err(error) = store_sync.ensure_current(key).await {
            return refuse(&config, request, error.into_response()).await;
        }
    }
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

/// The id in a `/v1/sessions/{id}...` path (`restore` is an action, not an id).
pub fn session_id_in(path: &str) -> Option<&str> {
    path.strip_prefix("/v1/sessions/")?
        .split('/')
        .next()
        .filter(|id| !id.is_empty() && *id != "restore")
}
