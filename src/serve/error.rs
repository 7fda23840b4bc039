//! The one error shape of every 4xx and 5xx answer: `{"error": {"code", "message", "field"}}`.
//! A message or field may repeat what the client sent (a part's name, serde's quote of a
//! value); both are cut when the error is built, so no answer echoes a large body back.
use super::persist::session_store::StoreError;
use super::wire::TIMESTAMP_FIELD;
use crate::track::elapsed::ClockError;
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Serialize;
use std::borrow::Cow;

/// The most characters of a client's text an error repeats where it names one (`field`, a
/// part's name) ...
pub const MAX_ECHO_CHARS: usize = 200;
/// ... and the most of a whole message, which may quote a value the client sent.
pub const MAX_MESSAGE_CHARS: usize = 1024;
/// A cut message keeps its end too: serde's ends with where in the body the fault is.
const MESSAGE_TAIL_CHARS: usize = 100;
pub const TRUNCATED: &str = "…(truncated)";

/// `text` cut to its first `max_chars` characters, marked as cut.
pub fn truncate_echo(text: &str, max_chars: usize) -> Cow<'_, str> {
    match text.char_indices().nth(max_chars) {
        None => Cow::Borrowed(text),
        Some((end, _)) => Cow::Owned(format!("{}{TRUNCATED}", &text[..end])),
    }
}

/// A message of at most `MAX_MESSAGE_CHARS` characters and the marker: its start and its end.
fn capped_message(message: String) -> String {
    let Some((head_end, _)) = message
        .char_indices()
        .nth(MAX_MESSAGE_CHARS - MESSAGE_TAIL_CHARS)
    else {
        return message;
    };
    let tail_start = message
        .char_indices()
        .rev()
        .nth(MESSAGE_TAIL_CHARS - 1)
        .map_or(head_end, |(start, _)| start.max(head_end));
    format!(
        "{}{TRUNCATED}{}",
        &message[..head_end],
        &message[tail_start..]
    )
}

#[derive(Debug, Clone, PartialEq)]
pub struct ApiError {
    pub status: StatusCode,
    /// Stable and machine-readable; also the `reason` label of the rejected-requests metric.
    pub code: &'static str,
    pub message: String,
    /// The request field, part or header at fault, where there is one.
    pub field: Option<String>,
    pub retry_after_s: Option<u64>,
}

/// A store that failed is worth a retry soon: most outages are a restart or a failover.
const STORE_RETRY_AFTER_S: u64 = 1;

/// Put on every error response so the metrics middleware can count rejections by reason.
#[derive(Debug, Clone, Copy)]
pub struct RejectionReason(pub &'static str);

#[derive(Serialize)]
struct ErrorBody<'a> {
    error: ErrorDetail<'a>,
}

#[derive(Serialize)]
struct ErrorDetail<'a> {
    code: &'a str,
    message: &'a str,
    field: Option<&'a str>,
}

impl ApiError {
    pub fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        Self {
            status,
            code,
            message: capped_message(message.into()),
            field: None,
            retry_after_s: None,
        }
    }

    pub fn with_field(mut self, field: impl Into<String>) -> Self {
        let field = field.into();
        self.field = Some(truncate_echo(&field, MAX_ECHO_CHARS).into_owned());
        self
    }

    /// 400: the body could not be read as the format it claims.
    pub fn malformed(code: &'static str, message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, code, message)
    }

    /// 422: well-formed, but a value is not acceptable.
    pub fn invalid(
        code: &'static str,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, code, message).with_field(field)
    }

    pub fn session_not_found(id: &str) -> Self {
        Self::new(
            StatusCode::NOT_FOUND,
            "session_not_found",
            format!("no session `{id}`: it never existed, was deleted, or expired"),
        )
        .with_field("session_id")
    }

    /// 401: a `/v1` route without a bearer token this server accepts (src/serve/auth.rs adds
    /// the WWW-Authenticate challenge).
    pub fn unauthorized(message: impl Into<String>) -> Self {
        Self::new(StatusCode::UNAUTHORIZED, "unauthorized", message).with_field("authorization")
    }

    /// 408: the body did not arrive within `body_read_timeout_s`; the connection closes.
    pub fn body_timeout(seconds: u64) -> Self {
        Self::new(
            StatusCode::REQUEST_TIMEOUT,
            "body_timeout",
            format!("the request body did not arrive within {seconds} s of its headers"),
        )
    }

    /// 409: a restore never replaces a session that is open.
    pub fn session_exists(id: &str) -> Self {
        Self::new(
            StatusCode::CONFLICT,
            "session_exists",
            format!("a session `{id}` is open here already; delete it first to replace it"),
        )
        .with_field("session_id")
    }

    /// 409: a session's timesteps run in increasing order.
    pub fn timestep_not_increasing(timestep: i64, last: i64) -> Self {
        Self::new(
            StatusCode::CONFLICT,
            "timestep_not_increasing",
            format!("timestep {timestep} is not after the session's last timestep {last}"),
        )
        .with_field("timestep")
    }

    /// A timestep's `timestamp` that cannot follow the session's last: 409 when it does not
    /// increase, 422 when it is missing after the session has sent timestamps.
    pub fn from_clock(error: ClockError) -> Self {
        let (status, code) = match error {
            ClockError::NotIncreasing { .. } => (StatusCode::CONFLICT, "timestamp_not_increasing"),
            ClockError::Missing { .. } => (StatusCode::UNPROCESSABLE_ENTITY, "missing_field"),
        };
        Self::new(status, code, error.to_string()).with_field(TIMESTAMP_FIELD)
    }

    /// 429: a viewer past `max_event_streams_per_session` or `max_event_streams` (`field`).
    pub fn too_many_event_streams(field: &str, limit: usize, retry_after_s: u64) -> Self {
        Self {
            retry_after_s: Some(retry_after_s),
            ..Self::new(
                StatusCode::TOO_MANY_REQUESTS,
                "too_many_event_streams",
                format!(
                    "{limit} event streams are open, the most this service keeps (`{field}`); \
                     close one or retry later"
                ),
            )
        }
    }

    pub fn too_many_sessions(max_sessions: usize) -> Self {
        Self::new(
            StatusCode::TOO_MANY_REQUESTS,
            "too_many_sessions",
            format!("{max_sessions} sessions are open, the configured maximum; delete one first"),
        )
    }

    /// 503 while the server shuts down; `message` says what the client should do.
    pub fn draining(message: &str) -> Self {
        Self::new(StatusCode::SERVICE_UNAVAILABLE, "draining", message)
    }

    /// 500: with a `state_dir`, a request whose result cannot be saved is not taken.
    pub fn state_not_saved(error: &anyhow::Error) -> Self {
        Self::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "state_not_saved",
            format!(
                "the session's state could not be saved, so the request was not taken: {error:#}"
            ),
        )
    }

    /// 500: a `DELETE` whose saved state could not be removed leaves the session open, or
    /// it would come back after a restart.
    pub fn state_not_removed(error: &anyhow::Error) -> Self {
        Self::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "state_not_removed",
            format!("the session's saved state could not be removed, so it stays open: {error:#}"),
        )
    }

    /// 503: the session store did not answer (in time); the request changed nothing.
    pub fn store_unavailable(error: &StoreError) -> Self {
        Self {
            retry_after_s: Some(STORE_RETRY_AFTER_S),
            ..Self::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "store_unavailable",
                format!("{error}; the request changed nothing, retry it"),
            )
            .with_field("state_store")
        }
    }

    /// 503: another replica moved the session on meanwhile; the request changed nothing, and
    /// its retry is answered from the newest state.
    pub fn session_moved(id: &str) -> Self {
        Self {
            retry_after_s: Some(0),
            ..Self::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "session_moved",
                format!(
                    "session `{id}` was moved on by another replica meanwhile; the request \
                     changed nothing, retry it"
                ),
            )
        }
    }

    pub fn payload_too_large(limit: usize) -> Self {
        Self::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "payload_too_large",
            format!("the request body exceeds the limit of {limit} bytes"),
        )
    }

    pub fn unsupported_media_type(expected: &str, got: Option<&str>) -> Self {
        Self::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
            format!(
                "expected content type {expected}, got {}",
                got.unwrap_or("none")
            ),
        )
        .with_field("content-type")
    }

    pub fn queue_full(retry_after_s: u64) -> Self {
        Self {
            retry_after_s: Some(retry_after_s),
            ..Self::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "queue_full",
                "the model worker's queue is full; retry later",
            )
        }
    }

    pub fn busy_decoding(retry_after_s: u64) -> Self {
        Self {
            retry_after_s: Some(retry_after_s),
            ..Self::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "decoders_busy",
                "as many requests as this service decodes at once are decoding; retry later",
            )
        }
    }

    /// The worker dropped a job unanswered: it failed on it (a panic, caught) or it stopped.
    pub fn worker_failed() -> Self {
        Self::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "worker_failed",
            "the model worker failed on this request; the sessions in it were closed",
        )
    }

    pub fn worker_unavailable() -> Self {
        Self::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "worker_unavailable",
            "the model worker is not running",
        )
    }

    pub fn internal(message: impl Into<String>) -> Self {
        Self::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", message)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = ErrorBody {
            error: ErrorDetail {
                code: self.code,
                message: &self.message,
                field: self.field.as_deref(),
            },
        };
        let mut response = (self.status, Json(body)).into_response();
        if let Some(seconds) = self.retry_after_s {
            response
                .headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from(seconds));
        }
        response.extensions_mut().insert(RejectionReason(self.code));
        response
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_fields_and_messages_are_cut_on_char_boundaries_and_marked() {
        let long = "é".repeat(3 * MAX_MESSAGE_CHARS);
        let error = ApiError::invalid("invalid_field", long.clone(), format!("`{long}` at 7"));
        let field = error.field.unwrap();
        assert_eq!(
            field.chars().count(),
            MAX_ECHO_CHARS + TRUNCATED.chars().count()
        );
        assert!(field.ends_with(TRUNCATED));
        let shown = MAX_MESSAGE_CHARS + TRUNCATED.chars().count();
        assert_eq!(error.message.chars().count(), shown);
        assert!(error.message.starts_with("`é") && error.message.ends_with("é` at 7"));
        let short = ApiError::invalid("invalid_field", "cameras", "short");
        assert_eq!(
            (short.field.unwrap(), short.message),
            ("cameras".into(), "short".into())
        );
        assert_eq!(truncate_echo("ab", 2), "ab");
        assert_eq!(truncate_echo("abc", 2), format!("ab{TRUNCATED}"));
    }
}
