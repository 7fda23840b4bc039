//! With a `state_dir`, every change the worker makes to a session is saved before it is
//! answered, so the session outlives a restart; a snapshot is bound to the served model and
//! signed with `snapshot_key` if there is one.
use super::model_sessions::ModelSession;
use crate::serve::error::ApiError;
use crate::serve::persist::seal::SnapshotSeal;
use crate::serve::persist::snapshot;
use crate::serve::persist::state_dir::StateDir;
use crate::serve::session_registry::SessionRecord;

pub struct Persistence {
    state_dir: Option<StateDir>,
    seal: SnapshotSeal,
}

impl Persistence {
    pub fn new(state_dir: Option<StateDir>, seal: SnapshotSeal) -> Self {
        Self { state_dir, seal }
    }

    pub fn seal(&self) -> &SnapshotSeal {
        &self.seal
    }

    /// Whether sessions are saved (there is a `state_dir`).
    pub fn is_durable(&self) -> bool {
        self.state_dir.is_some()
    }

    /// The session as snapshot bytes; `record` is its public record.
    pub fn snapshot(&self, session: &ModelSession, record: SessionRecord) -> Vec<u8> {
        snapshot::encode(&session.state(record), &self.seal)
    }

    /// Saves the session's state to `state_dir`, if there is one; `record` is its public
    /// record as it is to be published.
    pub fn save(&self, session: &ModelSession, record: SessionRecord) -> Result<(), ApiError> {
        let Some(dir) = &self.state_dir else {
            return Ok(());
        };
        let id = record.id.clone();
        let bytes = self.snapshot(session, record);
        dir.save(&id, &bytes).map_err(|err| {
            tracing::error!(session_id = %id, "{err:#}");
            ApiError::state_not_saved(&err)
        })
    }

    /// Forgets the session's saved state.
    pub fn forget(&self, id: &str) {
        if let Some(dir) = &self.state_dir {
            if let Err(err) = dir.remove(id) {
                tracing::error!(session_id = %id, "{err:#}");
            }
        }
    }
}
