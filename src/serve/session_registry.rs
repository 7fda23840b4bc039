//! The public record of every open session: what the HTTP side validates requests against
//! and answers reads from. The model state of a session (scene cache, track queries) lives
//! with the worker; the worker publishes each step's tracks here.
use super::error::ApiError;
use super::metrics::Metrics;
use super::wire::{CameraInfo, SessionInfo, TimestepEvent, TrackState, TrackView};
use crate::dataset::Area;
use crate::geometry::Camera;
use rand::RngCore;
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

/// 128 random bits from the OS-seeded CSPRNG, as hex: unguessable, so the id is the capability.
pub fn new_session_id() -> String {
    let mut bytes = [0u8; 16];
    rand::rng().fill_bytes(&mut bytes);
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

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
    #[serde(skip, default = "Instant::now")]
    last_activity: Instant,
    /// Dropped with the record, which ends every viewer's stream.
    #[serde(skip, default = "viewer_channel")]
    events: EventSender,
}

fn viewer_channel() -> EventSender {
    broadcast::channel(VIEWER_BACKLOG).0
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
            .expect("the current time formats as RFC 3339");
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
            last_activity: Instant::now(),
            events: viewer_channel(),
        }
    }

    /// One answered timestep: what `publish` records, and what a snapshot of the step holds.
    pub fn advance(&mut self, step: &AnsweredStep, tracks: Vec<TrackView>) {
        self.last_timestep = Some(step.timestep);
        self.last_timestamp = step.timestamp;
        self.frames_processed += 1;
        if step.missing_cameras {
            self.missing_camera_frames += 1;
        }
        self.tracks = tracks;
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
        table.records.insert(record.id.clone(), record);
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
        id: &str,
        read: impl FnOnce(&SessionRecord) -> T,
    ) -> Result<T, ApiError> {
        let mut table = self.lock();
        let record = table
            .records
            .get_mut(id)
            .ok_or_else(|| ApiError::session_not_found(id))?;
        record.last_activity = Instant::now();
        Ok(read(record))
    }

    /// A copy of the session's record, without counting as activity (snapshots read it).
    pub fn record(&self, id: &str) -> Option<SessionRecord> {
        self.lock().records.get(id).cloned()
    }

    /// The last answered timestep of session `id`; `None` before its first, or when it is
    /// gone. The worker orders a session's timesteps by it.
    pub fn last_timestep(&self, id: &str) -> Option<i64> {
        self.lock().records.get(id).and_then(|r| r.last_timestep)
    }

    /// The last answered timestamp of session `id`, when its timesteps carry them.
    pub fn last_timestamp(&self, id: &str) -> Option<f64> {
        self.lock().records.get(id).and_then(|r| r.last_timestamp)
    }

    /// The session's cameras, marking it as used now.
    pub fn touch(&self, id: &str) -> Result<Arc<Vec<Camera>>, ApiError> {
        self.read_active(id, |record| Arc::clone(&record.cameras))
    }

    pub fn info(&self, id: &str) -> Result<SessionInfo, ApiError> {
        self.read_active(id, |record| self.info_of(record))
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

    /// Whether `owner` may reach session `id`: true when there is no such session, so that
    /// the handler answers its own 404.
    pub fn reachable_by(&self, id: &str, owner: Option<&str>) -> bool {
        self.lock()
            .records
            .get(id)
            .is_none_or(|record| record.owner.as_deref() == owner)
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

    pub fn tracks(&self, id: &str) -> Result<TrackState, ApiError> {
        self.read_active(id, |record| TrackState {
            session_id: record.id.clone(),
            timestep: record.last_timestep,
            tracks: record.tracks.clone(),
        })
    }

    /// The worker's answer to a step becomes the session's public state (if it still exists).
    pub fn publish(&self, id: &str, step: &AnsweredStep, tracks: Vec<TrackView>) {
        let mut table = self.lock();
        if let Some(record) = table.records.get_mut(id) {
            record.advance(step, tracks);
        }
        self.update_track_gauge(&table);
    }

    /// The session's state now, as an event, and a subscription to the events after it; taken
    /// together, so no timestep falls between them.
    pub fn watch(
        &self,
        id: &str,
    ) -> Result<(TimestepEvent, broadcast::Receiver<Arc<str>>), ApiError> {
        let mut table = self.lock();
        if table.viewing_ended {
            return Err(ApiError::draining(
                "the server is shutting down; connect to another replica",
            ));
        }
        let record = table
            .records
            .get_mut(id)
            .ok_or_else(|| ApiError::session_not_found(id))?;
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
    pub fn frames_wanted(&self, id: &str) -> bool {
        self.lock()
            .records
            .get(id)
            .is_some_and(|r| r.viewer_frames && r.events.receiver_count() > 0)
    }

    /// Sends an answered timestep to the session's viewers, if it has any.
    pub fn broadcast(&self, event: &TimestepEvent) {
        let Some(sender) = self
            .lock()
            .records
            .get(&event.session_id)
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

    pub fn remove(&self, id: &str) -> bool {
        let mut table = self.lock();
        let removed = table.records.remove(id).is_some();
        self.metrics.active_sessions.set(table.records.len() as i64);
        self.update_track_gauge(&table);
        removed
    }

    /// Removes and returns the ids of sessions idle for longer than the timeout.
    pub fn expire_idle(&self, now: Instant) -> Vec<String> {
        let mut table = self.lock();
        let expired: Vec<String> = table
            .records
            .values()
            .filter(|r| now.saturating_duration_since(r.last_activity) > self.idle_timeout)
            .map(|r| r.id.clone())
            .collect();
        for id in &expired {
            table.records.remove(id);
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
