//! Reading a request body: within the size limit, of the content type the endpoint takes.
//! Past the limit the rest is read and dropped (up to as much again), so a client still
//! sending gets its 413 rather than a reset connection; memory never holds more than the limit.
use super::error::ApiError;
use axum::body::{Body, Bytes};
use axum::http::{header, HeaderMap};
use futures_util::StreamExt;

pub async fn read_limited(body: Body, limit: usize) -> Result<Bytes, ApiError> {
    let mut stream = body.into_data_stream();
    let mut kept: Vec<u8> = Vec::new();
    let mut total = 0usize;
    while let Some(chunk) = stream.next().await {
        let chunk = chunk.map_err(|e| {
            ApiError::malformed("invalid_body", format!("cannot read the body: {e}"))
        })?;
        total += chunk.len();
        if total <= limit {
            kept.extend_from_slice(&chunk);
        } else if total > limit.saturating_mul(2) {
            break;
        } else if !kept.is_empty() {
            kept = Vec::new();
        }
    }
    if total > limit {
        return Err(ApiError::payload_too_large(limit));
    }
    Ok(Bytes::from(kept))
}

/// 415 unless the request's content type is `expected`, whatever its parameters.
pub fn require_content_type(headers: &HeaderMap, expected: &str) -> Result<(), ApiError> {
    let content_type = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok());
    let matches = content_type
        .and_then(|v| v.split(';').next())
        .is_some_and(|v| v.trim().eq_ignore_ascii_case(expected));
    if !matches {
        return Err(ApiError::unsupported_media_type(expected, content_type));
    }
    Ok(())
}
