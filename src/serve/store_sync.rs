//! With a `state_store`, a replica answers a session from the store's newest state of it. So
//! when the proxy's ring moves a session (a replica died, or came back), the next request on
//! it goes on with the same tracks, and a replica holding a stale copy never answers from it.
use super::dispatch::Dispatcher;
use super::error::ApiError;
use super::metrics::Metrics;
use super::persist::seal::SnapshotSeal;
use super::persist::session_store::{SessionStore, StoreError};
use super::persist::snapshot;
use super::session_key::public_id;
use super::session_registry::Sessions;
use super::worker::Job;
use std::sync::Arc;

pub struct StoreSync {
    store: Option<SessionStore>,
    sessions: Arc<Sessions>,
    worker: Arc<Dispatcher>,
    seal: SnapshotSeal,
    metrics: Arc<Metrics>,
}

impl StoreSync {
    pub fn new(
        store: Option<SessionStore>,
        sessions: Arc<Sessions>,
        worker: Arc<Dispatcher>,
        seal: SnapshotSeal,
        metrics: Arc<Metrics>,
    ) -> Self {
        Self {
            store,
            sessions,
            worker,
            seal,
            metrics,
        }
    }

    /// Whether sessions are shared with other replicas through a store.
    pub fn is_shared(&self) -> bool {
        self.store.is_some()
    }

    /// Makes this replica's copy of session `key` the store's newest: loads it when the store
    /// is ahead (or this replica has none), and lets it go when the store has none (it was
    /// deleted elsewhere, or expired). Then the request is answered as usual, 404 included.
    pub async fn ensure_current(&self, key: &str) -> Result<(), ApiError> {
        let Some(store) = &self.store else {
            return Ok(());
        };
        let stored = store.version(key).await.map_err(|e| self.unavailable(&e))?;
        let local = self.sessions.version(key);
        match stored {
            None if local.is_some() => {
                self.sessions.remove(key);
                self.worker.close(key.to_owned());
                Ok(())
            }
            None => Ok(()),
            Some(version) if local == Some(version) => Ok(()),
            Some(_) => self.load(store, key).await,
        }
    }

    async fn load(&self, store: &SessionStore, key: &str) -> Result<(), ApiError> {
        let Some(stored) = store.load(key).await.map_err(|e| self.unavailable(&e))? else {
            // Deleted between the two reads: the request's own 404 follows.
            return Ok(());
        };
        let state = snapshot::decode(&stored.state, &self.seal).map_err(|e| {
            ApiError::internal(format!(
                "the session store holds session `{}` in a form this server cannot read: {e}",
                public_id(key)
            ))
        })?;
        if state.record.key() != key {
            return Err(ApiError::internal(format!(
                "the session store's entry for `{}` holds another session",
                public_id(key)
            )));
        }
        let reservation = match self.sessions.version(key) {
            Some(_) => None,
            None => Some(self.sessions.reserve()?),
        };
        self.worker
            .ask(|reply| Job::Adopt {
                state: Box::new(state),
                reservation,
                reply,
            })
            .await?;
        self.metrics.store_loads.inc();
        Ok(())
    }

    fn unavailable(&self, error: &StoreError) -> ApiError {
        tracing::error!("{error}");
        ApiError::store_unavailable(error)
    }
}
