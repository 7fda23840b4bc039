//! Where sessions outlive their worker: nowhere, a `state_dir` of this node, or a
//! `state_store` that every replica shares. Every change the worker makes to a session is
//! saved before it is answered; a snapshot is bound to the served model and signed with
//! `snapshot_key` if there is one.
use super::model_sessions::ModelSession;
use crate::serve::error::ApiError;
use crate::serve::persist::seal::SnapshotSeal;
use crate::serve::persist::session_store::{SessionStore, Written};
use crate::serve::persist::snapshot;
use crate::serve::persist::state_dir::StateDir;
use crate::serve::session_key::public_id;
use crate::serve::session_registry::SessionRecord;
use tokio::runtime::Handle;

pub enum Durability {
    /// Sessions live as long as the process.
    Memory,
    Dir(StateDir),
    /// Calls made on `runtime` (the server's), from the worker thread.
    Store {
        store: SessionStore,
        runtime: Handle,
    },
}

pub struct Persistence {
    durability: Durability,
    seal: SnapshotSeal,
}

impl Persistence {
    pub fn new(durability: Durability, seal: SnapshotSeal) -> Self {
        Self { durability, seal }
    }

    pub fn seal(&self) -> &SnapshotSeal {
        &self.seal
    }

    /// Whether sessions are saved somewhere.
    pub fn is_durable(&self) -> bool {
        !matches!(self.durability, Durability::Memory)
    }

    /// The session as snapshot bytes; `record` is its public record.
    pub fn snapshot(
        &self,
        session: &ModelSession,
        record: SessionRecord,
    ) -> Result<Vec<u8>, ApiError> {
        snapshot::encode(&session.state(record), &self.seal)
            .map_err(|e| ApiError::internal(format!("{e:#}")))
    }

    /// Saves a session that is new here (opened or restored). The store takes it only if it
    /// holds no session of that key: 409 otherwise, whichever replica opened that one.
    pub fn create(&self, session: &ModelSession, record: SessionRecord) -> Result<(), ApiError> {
        self.save(session, record, None)
    }

    /// Saves a session after a timestep; `record` has been advanced by it. The store takes it
    /// only over the state before that timestep.
    pub fn commit(&self, session: &ModelSession, record: SessionRecord) -> Result<(), ApiError> {
        let before = record.frames_processed.saturating_sub(1);
        self.save(session, record, Some(before))
    }

    fn save(
        &self,
        session: &ModelSession,
        record: SessionRecord,
        expected: Option<u64>,
    ) -> Result<(), ApiError> {
        let key = record.key();
        let version = record.frames_processed;
        match &self.durability {
            Durability::Memory => Ok(()),
            Durability::Dir(dir) => {
                let bytes = self.snapshot(session, record)?;
                dir.save(&key, &bytes).map_err(|err| {
                    tracing::error!(session_id = %public_id(&key), "{err:#}");
                    ApiError::state_not_saved(&err)
                })
            }
            Durability::Store { store, runtime } => {
                let bytes = self.snapshot(session, record)?;
                match runtime.block_on(store.write(&key, expected, version, &bytes)) {
                    Ok(Written::Done) => Ok(()),
                    Ok(Written::Conflict) if expected.is_none() => {
                        Err(ApiError::session_exists(public_id(&key)))
                    }
                    Ok(Written::Conflict) => Err(ApiError::session_moved(public_id(&key))),
                    Err(err) => Err(ApiError::store_unavailable(&err)),
                }
            }
        }
    }

    /// Deletes the session's saved state; an error when it could not, and then the session
    /// must stay open, or it would come back after a restart.
    pub fn forget(&self, key: &str) -> Result<(), ApiError> {
        match &self.durability {
            Durability::Memory => Ok(()),
            Durability::Dir(dir) => dir.remove(key).map_err(|err| {
                tracing::error!(session_id = %public_id(key), "{err:#}");
                ApiError::state_not_removed(&err)
            }),
            Durability::Store { store, runtime } => runtime
                .block_on(store.delete(key))
                .map_err(|err| ApiError::store_unavailable(&err)),
        }
    }

    /// This worker lets the session go (idle, or its state in doubt after a panic). A node's
    /// own saved state goes with it; the store's copy stays for the replica that goes on with
    /// it, and expires by itself once nobody does.
    pub fn release(&self, key: &str) {
        if let Durability::Dir(_) = self.durability {
            if let Err(err) = self.forget(key) {
                tracing::error!(session_id = %public_id(key), "{}", err.message);
            }
        }
    }
}
