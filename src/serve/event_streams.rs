//! How many event streams (`GET /v1/sessions/{id}/events`) are open, per session and in all.
//! A stream never ends by itself and holds its connection, so without a cap viewers that
//! never read could take every one of `max_connections` for good: `/healthz` and
//! `POST .../frames` would then wait in the listen backlog for everyone. Each admitted
//! stream holds a `StreamSlot`, which gives its place back when the stream is dropped (its
//! client went away, its session closed, or the server drains).
use std::collections::HashMap;
use std::sync::{Arc, Mutex, MutexGuard};

/// Which cap a refused stream hit: the config field that sets it, and its value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StreamCap {
    pub field: &'static str,
    pub limit: usize,
}

#[derive(Default)]
struct Open {
    total: usize,
    by_session: HashMap<String, usize>,
}

pub struct EventStreams {
    per_session: usize,
    total: usize,
    open: Mutex<Open>,
}

/// One admitted stream's place; dropping it frees the place.
pub struct StreamSlot {
    streams: Arc<EventStreams>,
    session_id: String,
}

impl EventStreams {
    pub fn new(per_session: usize, total: usize) -> Self {
        Self {
            per_session,
            total,
            open: Mutex::new(Open::default()),
        }
    }

    /// A place for one more stream of `session_id`, or the cap it would pass.
    pub fn admit(self: &Arc<Self>, session_id: &str) -> Result<StreamSlot, StreamCap> {
        let mut open = self.lock();
        if open.total >= self.total {
            return Err(StreamCap {
                field: "max_event_streams",
                limit: self.total,
            });
        }
        let of_session = open.by_session.get(session_id).copied().unwrap_or(0);
        if of_session >= self.per_session {
            return Err(StreamCap {
                field: "max_event_streams_per_session",
                limit: self.per_session,
            });
        }
        open.total += 1;
        open.by_session
            .insert(session_id.to_owned(), of_session + 1);
        Ok(StreamSlot {
            streams: Arc::clone(self),
            session_id: session_id.to_owned(),
        })
    }

    /// Streams open now, in all.
    pub fn open(&self) -> usize {
        self.lock().total
    }

    // The counts stay consistent whatever panicked while holding the lock: each update is
    // one step, so a poisoned lock is still safe to use.
    fn lock(&self) -> MutexGuard<'_, Open> {
        self.open
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

impl Drop for StreamSlot {
    fn drop(&mut self) {
        let mut open = self.streams.lock();
        open.total = open.total.saturating_sub(1);
        if let Some(count) = open.by_session.get_mut(&self.session_id) {
            *count = count.saturating_sub(1);
            if *count == 0 {
                open.by_session.remove(&self.session_id);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_cap_refuses_past_its_limit_and_a_dropped_slot_frees_its_place() {
        let streams = Arc::new(EventStreams::new(2, 3));
        let a1 = streams.admit("a").unwrap();
        let _a2 = streams.admit("a").unwrap();
        let refused = streams.admit("a").err().unwrap();
        assert_eq!(refused.field, "max_event_streams_per_session");
        let _b1 = streams.admit("b").unwrap();
        let refused = streams.admit("c").err().unwrap();
        assert_eq!(
            refused,
            StreamCap {
                field: "max_event_streams",
                limit: 3
            }
        );
        drop(a1);
        assert_eq!(streams.open(), 2);
        let _a3 = streams.admit("a").unwrap();
        assert_eq!(streams.open(), 3);
    }
}
