//! `GET /v1/sessions/{id}/events`: the session live, as Server-Sent Events. One `timestep`
//! event per answered timestep (the first is the state at connecting), keep-alive comments in
//! between. A viewer more than a few events behind skips to the newest rather than making
//! the server hold more for it; the stream ends when the session closes or the server drains.
//! Streams are capped (`event_streams`); one past a cap is refused and its connection closed,
//! so that refused viewers cannot hold connections either.
use crate::serve::config::ServeConfig;
use crate::serve::error::ApiError;
use crate::serve::event_streams::EventStreams;
use crate::serve::session_key::SessionKey;
use crate::serve::session_registry::Sessions;
use axum::extract::{Extension, State};
use axum::http::{header, HeaderValue};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use futures_util::stream::{self, Stream, StreamExt};
use std::convert::Infallible;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::broadcast::{self, error::RecvError};

pub const EVENT_NAME: &str = "timestep";
/// Below the proxies' and the server's own idle timeouts (`keep_alive_timeout_s`, 15 s).
const KEEP_ALIVE: Duration = Duration::from_secs(10);

pub async fn events(
    State(sessions): State<Arc<Sessions>>,
    State(streams): State<Arc<EventStreams>>,
    State(config): State<Arc<ServeConfig>>,
    Extension(SessionKey(key)): Extension<SessionKey>,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, Response> {
    let (now, receiver) = sessions.watch(&key).map_err(IntoResponse::into_response)?;
    let slot = streams.admit(&key).map_err(|cap| {
        let refusal = ApiError::too_many_event_streams(cap.field, cap.limit, config.retry_after_s);
        let mut response = refusal.into_response();
        response
            .headers_mut()
            .insert(header::CONNECTION, HeaderValue::from_static("close"));
        response
    })?;
    let first = serde_json::to_string(&now).map_err(|e| {
        ApiError::internal(format!("cannot serialize the session's state: {e}")).into_response()
    })?;
    // The stream holds the slot: the place is freed when the stream is dropped.
    let events = timesteps(first.into(), receiver).map(move |json| {
        let _held = &slot;
        Ok(Event::default().event(EVENT_NAME).data(&*json))
    });
    Ok(Sse::new(events).keep_alive(KeepAlive::new().interval(KEEP_ALIVE)))
}

/// `first`, then each event's JSON as it is sent, skipping those a slow reader fell too far
/// behind for; ends when the sending side is gone.
fn timesteps(
    first: Arc<str>,
    receiver: broadcast::Receiver<Arc<str>>,
) -> impl Stream<Item = Arc<str>> {
    let later = stream::unfold(receiver, |mut receiver| async move {
        loop {
            match receiver.recv().await {
                Ok(json) => return Some((json, receiver)),
                Err(RecvError::Lagged(skipped)) => {
                    tracing::debug!(
                        skipped,
                        "a viewer fell behind; it skips to the newest event"
                    )
                }
                Err(RecvError::Closed) => return None,
            }
        }
    });
    stream::once(async { first }).chain(later)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_reader_that_falls_behind_skips_to_the_newest_events_and_the_stream_ends_with_its_session(
    ) {
        let (sender, receiver) = broadcast::channel(4);
        for step in 0..10 {
            sender.send(Arc::from(step.to_string())).unwrap();
        }
        drop(sender);
        let read: Vec<Arc<str>> = timesteps("state".into(), receiver).collect().await;
        let read: Vec<&str> = read.iter().map(|json| &**json).collect();
        assert_eq!(read, ["state", "6", "7", "8", "9"]);
    }
}
