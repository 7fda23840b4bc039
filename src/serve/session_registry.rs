//! The public record of every open session: what the HTTP side validates requests against
//! and answers reads from. The model state of a session (scene cache, track queries) lives
//! with the worker; the worker publishes each step's tracks here. Sessions are filed by key
//! (`session_key`), so each token sees only its own ids.
use super::error::ApiError;
use super::metrics::Metrics;
use super::session_key::{public_id, session_key};
use super::wire::{CameraInfo, FrameAnswer, SessionInfo, TimestepEvent, TrackState, TrackView};
use crate::dataset::Area;
use crate::geometry::Camera;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use tokio::sync::broadcast;

/// Events a viewer may fall behind by before it skips to the newest: a slow client costs at
/// most this many events of memory, never more.
const VIEWER_BACKLOG: usize = 4;

/// A session's event stream for viewers, each event its JSON text (serialized once).
pub type EventSender = broadcast::Sender<Arc<str>>;

/// Serialized whole into a session snapshot (src/serve/persist), all but the idle clock,
/// which a restored session starts afresh.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SessionRecord {
    pub id: String,
    pub scene: Option<String>,
    #[serde(with = "super::persist::cameras")]
    pub cameras: Arc<Vec<Camera>>,
    pub created_at: String,
    pub last_timestep: Option<i64>,
    /// The last answered timestep's `timestamp`, seconds; once set, every later timestep
    /// needs one, greater (`track::Elapsed`).
    #[serde(default)]
    pub last_timestamp: Option<f64>,
    pub frames_processed: u64,
    /// Answered timesteps that lacked at least one of the session's cameras.
    #[serde(default)]
    pub missing_camera_frames: u64,
    pub tracks: Vec<TrackView>,
    /// The hex SHA-256 of the bearer token that opened it (src/serve/auth.rs); `None` when
    /// auth is off. Only that token reaches the session.
    #[serde(default)]
    pub owner: Option<String>,
    pub area: Area,
    /// Its events carry camera frames (asked for at creation, allowed by the server).
    #[serde(default)]
    pub viewer_frames: bool,
    /// The last timestep's answer, so that a client's retry of it (the same request, after
    /// the answer was lost with a replica) is answered again rather than refused.
    #[serde(default)]
    pub last_answer: Option<StoredAnswer>,
    #[serde(skip, default = "Instant::now")]
    last_activity: Instant,
    /// Dropped with the record, which ends every viewer's stream.
    #[serde(skip, default = "viewer_channel")]
    events: EventSender,
}

fn viewer_channel() -> EventSender {
    broadcast::channel(VIEWER_BACKLOG).0
}

/// A timestep's answer, and the digest of the request it answered (`frames_digest`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredAnswer {
    pub request_digest: String,
    pub answer: FrameAnswer,
}

/// What a session keeps of a timestep it answered, beside the tracks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnsweredStep {
    pub timestep: i64,
    pub timestamp: Option<f64>,
    /// It lacked at least one of the session's cameras.
    pub missing_cameras: bool,
}

impl SessionRecord {
    pub fn new(id: String, scene: Option<String>, cameras: Vec<Camera>, area: Area) -> Self {
        let created_at = time::OffsetDateTime::now_utc()
            .format(&time::format_description::well_known::Rfc3339)
            .unwrap_or_default();
        Self {
            id,
            scene,
            cameras: Arc::new(cameras),
            created_at,
            last_timestep: None,
            last_timestamp: None,
            frames_processed: 0,
            missing_camera_frames: 0,
            tracks: Vec::new(),
            owner: None,
            area,
            viewer_frames: false,
            last_answer: None,
            last_activity: Instant::now(),
            events: viewer_channel(),
        }
    }

    /// Where the registry, the worker and persistence file it.
    pub fn key(&self) -> String {
        session_key(self.owner.as_deref(), &self.id)
    }

    /// One answered timestep: what `publish` records, and what a snapshot of the step holds.
    pub fn advance(&mut self, step: &AnsweredStep, answer: StoredAnswer) {
        self.last_timestep = Some(step.timestep);
        self.last_timestamp = step.timestamp;
        self.frames_processed += 1;
        if step.missing_cameras {
            self.missing_camera_frames += 1;
        }
        self.tracks = answer.answer.tracks.clone();
        self.last_answer = Some(answer);
        self.last_activity = Instant::now();
    }

    /// Tracks the answer reports (active or predicted): what the `active_tracks` gauge counts.
    fn reported_tracks(&self) -> usize {
        self.tracks
            .iter()
            .filter(|t| t.status.is_reported())
            .count()
    }
}

#[derive(Default)]
struct Table {
    records: HashMap<String, SessionRecord>,
    /// Slots promised to sessions the worker is still opening.
    reserved: usize,
    /// Set when the server drains: event streams have ended and no new one starts.
    viewing_ended: bool,
}

pub struct Sessions {
    table: Mutex<Table>,
    max_sessions: usize,
    idle_timeout: Duration,
    metrics: Arc<Metrics>,
}

/// A promised session slot; returned to the pool when dropped unused.
pub struct Reservation {
    sessions: Arc<Sessions>,
    committed: bool,
}

impl Reservation {
    pub fn commit(mut self, record: SessionRecord) {
        let mut table = self.sessions.lock();
        table.reserved -= 1;
        table.records.insert(record.key(), record);
        self.sessions
            .metrics
            .active_sessions
            .set(table.records.len() as i64);
        self.committed = true;
    }
}

impl Drop for Reservation {
    fn drop(&mut self) {
        if !self.committed {
            self.sessions.lock().reserved -= 1;
        }
    }
}

impl Sessions {
    pub fn new(max_sessions: usize, idle_timeout: Duration, metrics: Arc<Metrics>) -> Self {
        Self {
            table: Mutex::new(Table::default()),
            max_sessions,
            idle_timeout,
            metrics,
        }
    }

    fn lock(&self) -> MutexGuard<'_, Table> {
        // Every update below leaves the table consistent, so a panic elsewhere cannot poison it.
        self.table
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    pub fn reserve(self: &Arc<Self>) -> Result<Reservation, ApiError> {
        let mut table = self.lock();
        if table.records.len() + table.reserved >= self.max_sessions {
            return Err(ApiError::too_many_sessions(self.max_sessions));
        }
        table.reserved += 1;
        Ok(Reservation {
            sessions: Arc::clone(self),
            committed: false,
        })
    }

    /// Reads a session and counts the read as activity (it postpones idle expiry).
    fn read_active<T>(
        &self,
        key: &str,
        read: impl FnOnce(&SessionRecord) -> T,
    ) -> Result<T, ApiError> {
        let mut table = self.lock();
        let record = table
            .records
            .get_mut(key)
            .ok_or_else(|| ApiError::session_not_found(public_id(key)))?;
        record.last_activity = Instant::now();
        Ok(read(record))
    }

    /// A copy of the session's record, without counting as activity (snapshots read it).
    pub fn record(&self, key: &str) -> Option<SessionRecord> {
        self.lock().records.get(key).cloned()
    }

    /// How many timesteps the session has answered: the version of its state that the
    /// session store fences writes with. `None` when it is not open here.
    pub fn version(&self, key: &str) -> Option<u64> {
        self.lock().records.get(key).map(|r| r.frames_processed)
    }

    /// The last answered timestep of the session; `None` before its first, or when it is
    /// gone. The worker orders a session's timesteps by it.
    pub fn last_timestep(&self, key: &str) -> Option<i64> {
        self.lock().records.get(key).and_then(|r| r.last_timestep)
    }

    /// The last answered timestamp of the session, when its timesteps carry them.
    pub fn last_timestamp(&self, key: &str) -> Option<f64> {
        self.lock().records.get(key).and_then(|r| r.last_timestamp)
    }

    /// The answer to the session's last timestep, if `timestep` is that one and the request
    /// is the same (`request_digest`): a retry of a timestep that was answered.
    pub fn answered_before(
        &self,
        key: &str,
        timestep: i64,
        request_digest: &str,
    ) -> Option<FrameAnswer> {
        let table = self.lock();
        let last = table.records.get(key)?.last_answer.as_ref()?;
        (last.answer.timestep == timestep && last.request_digest == request_digest)
            .then(|| last.answer.clone())
    }

    /// The session's cameras, marking it as used now.
    pub fn touch(&self, key: &str) -> Result<Arc<Vec<Camera>>, ApiError> {
        self.read_active(key, |record| Arc::clone(&record.cameras))
    }

    pub fn info(&self, key: &str) -> Result<SessionInfo, ApiError> {
        self.read_active(key, |record| self.info_of(record))
    }

    fn info_of(&self, record: &SessionRecord) -> SessionInfo {
        SessionInfo {
            session_id: record.id.clone(),
            scene: record.scene.clone(),
            cameras: record.cameras.iter().map(CameraInfo::from).collect(),
            created_at: record.created_at.clone(),
            last_timestep: record.last_timestep,
            last_timestamp: record.last_timestamp,
            frames_processed: record.frames_processed,
            missing_camera_frames: record.missing_camera_frames,
            idle_timeout_s: self.idle_timeout.as_secs(),
            area: record.area,
            viewer_frames: record.viewer_frames,
            viewers: record.events.receiver_count(),
        }
    }

    /// The sessions `owner` opened (every session when auth is off).
    pub fn list(&self, owner: Option<&str>) -> Vec<SessionInfo> {
        let table = self.lock();
        let mut infos: Vec<_> = table
            .records
            .values()
            .filter(|r| r.owner.as_deref() == owner)
            .map(|r| self.info_of(r))
            .collect();
        infos.sort_by(|a, b| (&a.created_at, &a.session_id).cmp(&(&b.created_at, &b.session_id)));
        infos
    }

    pub fn tracks(&self, key: &str) -> Result<TrackState, ApiError> {
        self.read_active(key, |record| TrackState {
            session_id: record.id.clone(),
            timestep: record.last_timestep,
            tracks: record.tracks.clone(),
        })
    }

    /// The worker's answer to a step becomes the session's public state (if it still exists).
    pub fn publish(&self, key: &str, step: &AnsweredStep, answer: StoredAnswer) {
        let mut table = self.lock();
        if let Some(record) = table.records.get_mut(key) {
            record.advance(step, answer);
        }
        self.update_track_gauge(&table);
    }

    /// A newer state of a session open here (from the session store) replaces the record;
    /// its viewers stay connected.
    pub fn replace(&self, mut record: SessionRecord) {
        let mut table = self.lock();
        if let Some(old) = table.records.get(&record.key()) {
            record.events = old.events.clone();
        }
        table.records.insert(record.key(), record);
        self.update_track_gauge(&table);
    }

    /// The session's state now, as an event, and a subscription to the events after it; taken
    /// together, so no timestep falls between them.
    pub fn watch(
        &self,
        key: &str,
    ) -> Result<(TimestepEvent, broadcast::Receiver<Arc<str>>), ApiError> {
        let mut table = self.lock();
        if table.viewing_ended {
            return Err(ApiError::draining(
                "the server is shutting down; connect to another replica",
            ));
        }
        let record = table
            .records
            .get_mut(key)
            .ok_or_else(|| ApiError::session_not_found(public_id(key)))?;
        record.last_activity = Instant::now();
        let now = TimestepEvent {
            session_id: record.id.clone(),
            timestep: record.last_timestep,
            timestamp: record.last_timestamp,
            cameras_used: Vec::new(),
            tracks: record.tracks.clone(),
            frames: Vec::new(),
        };
        Ok((now, record.events.subscribe()))
    }

    /// Whether the session's next event should carry camera frames: it asked for them and
    /// someone is watching (frames nobody sees are not encoded).
    pub fn frames_wanted(&self, key: &str) -> bool {
        self.lock()
            .records
            .get(key)
            .is_some_and(|r| r.viewer_frames && r.events.receiver_count() > 0)
    }

    /// Sends an answered timestep to the session's viewers, if it has any.
    pub fn broadcast(&self, key: &str, event: &TimestepEvent) {
        let Some(sender) = self
            .lock()
            .records
            .get(key)
            .filter(|r| r.events.receiver_count() > 0)
            .map(|r| r.events.clone())
        else {
            return;
        };
        // Serialized outside the lock: with frames, an event is tens of kilobytes.
        match serde_json::to_string(event) {
            // A send fails only when the last viewer left meanwhile.
            Ok(json) => {
                let _ = sender.send(json.into());
            }
            Err(e) => tracing::error!(error = %e, "cannot serialize a viewer event"),
        }
    }

    /// Ends every event stream (their sessions stay) and refuses new ones: the server is
    /// draining, and an open stream would hold its shutdown up.
    pub fn end_viewing(&self) {
        let mut table = self.lock();
        table.viewing_ended = true;
        for record in table.records.values_mut() {
            record.events = viewer_channel();
        }
    }

    pub fn remove(&self, key: &str) -> bool {
        let mut table = self.lock();
        let removed = table.records.remove(key).is_some();
        self.metrics.active_sessions.set(table.records.len() as i64);
        self.update_track_gauge(&table);
        removed
    }

    /// Removes and returns the keys of sessions idle for longer than the timeout.
    pub fn expire_idle(&self, now: Instant) -> Vec<String> {
        let mut table = self.lock();
        let expired: Vec<String> = table
            .records
            .iter()
            .filter(|(_, r)| now.saturating_duration_since(r.last_activity) > self.idle_timeout)
            .map(|(key, _)| key.clone())
            .collect();
        for key in &expired {
            table.records.remove(key);
        }
        self.metrics.active_sessions.set(table.records.len() as i64);
        self.update_track_gauge(&table);
        expired
    }

    fn update_track_gauge(&self, table: &Table) {
        let reported: usize = table
            .records
            .values()
            .map(SessionRecord::reported_tracks)
            .sum();
        self.metrics.active_tracks.set(reported as i64);
    }
}
