//! The public record of every open session: what the HTTP side validates requests against
//! and answers reads from. The model state of a session (scene cache, track queries) lives
//! with the worker; the worker publishes each step's tracks here.
use super::api::{CameraInfo, SessionInfo, TrackState, TrackView};
use super::error::ApiError;
use super::metrics::Metrics;
use crate::geometry::Camera;
use crate::track::TrackStatus;
use axum::http::StatusCode;
use rand::RngCore;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// 128 random bits from the OS-seeded CSPRNG, as hex: unguessable, so the id is the capability.
pub fn new_session_id() -> String {
    let mut bytes = [0u8; 16];
    rand::rng().fill_bytes(&mut bytes);
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[derive(Debug, Clone)]
pub struct SessionRecord {
    pub id: String,
    pub scene: Option<String>,
    pub cameras: Arc<Vec<Camera>>,
    pub created_at: String,
    pub last_timestep: Option<i64>,
    pub frames_processed: u64,
    pub tracks: Vec<TrackView>,
    last_activity: Instant,
}

impl SessionRecord {
    pub fn new(id: String, scene: Option<String>, cameras: Vec<Camera>) -> Self {
        let created_at = time::OffsetDateTime::now_utc()
            .format(&time::format_description::well_known::Rfc3339)
            .expect("the current time formats as RFC 3339");
        Self {
            id,
            scene,
            cameras: Arc::new(cameras),
            created_at,
            last_timestep: None,
            frames_processed: 0,
            tracks: Vec::new(),
            last_activity: Instant::now(),
        }
    }

    fn active_tracks(&self) -> usize {
        self.tracks
            .iter()
            .filter(|t| t.status == TrackStatus::Active)
            .count()
    }
}

#[derive(Default)]
struct Table {
    records: HashMap<String, SessionRecord>,
    /// Slots promised to sessions the worker is still opening.
    reserved: usize,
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
            return Err(ApiError::new(
                StatusCode::TOO_MANY_REQUESTS,
                "too_many_sessions",
                format!(
                    "{} sessions are open, the configured maximum; delete one first",
                    self.max_sessions
                ),
            ));
        }
        table.reserved += 1;
        Ok(Reservation {
            sessions: Arc::clone(self),
            committed: false,
        })
    }

    /// The session's cameras, marking it as used now.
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
            frames_processed: record.frames_processed,
            idle_timeout_s: self.idle_timeout.as_secs(),
        }
    }

    pub fn list(&self) -> Vec<SessionInfo> {
        let table = self.lock();
        let mut infos: Vec<_> = table.records.values().map(|r| self.info_of(r)).collect();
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
    pub fn publish(&self, id: &str, timestep: i64, tracks: Vec<TrackView>) {
        let mut table = self.lock();
        if let Some(record) = table.records.get_mut(id) {
            record.last_timestep = Some(timestep);
            record.frames_processed += 1;
            record.tracks = tracks;
            record.last_activity = Instant::now();
        }
        self.update_track_gauge(&table);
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
        let active: usize = table
            .records
            .values()
            .map(SessionRecord::active_tracks)
            .sum();
        self.metrics.active_tracks.set(active as i64);
    }
}
