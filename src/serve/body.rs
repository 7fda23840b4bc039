//! Reading a request body within the size limit. Past the limit the rest is read and dropped
//! (up to as much again), so a client still sending gets its 413 rather than a reset
//! connection; memory never holds more than the limit.
use super::error::ApiError;
use axum::body::{Body, Bytes};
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
