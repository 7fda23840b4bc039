//! On start, every session saved in `state_dir` is reopened on the worker, before the server
//! listens, so a client goes on with its next timestep after a restart or a crash. A file
//! that cannot be restored is logged by name and left where it is, for its operator.
use super::error::ApiError;
use super::persist::seal::SnapshotSeal;
use super::persist::snapshot;
use super::persist::state_dir::StateDir;
use super::queue::JobQueue;
use super::session_registry::Sessions;
use super::worker::Job;
use anyhow::{anyhow, bail, Context, Result};
use std::path::Path;
use std::sync::Arc;
use tokio::sync::oneshot;

/// How many sessions came back.
pub fn restore_saved_sessions(
    dir: &StateDir,
    seal: &SnapshotSeal,
    queue: &JobQueue<Job>,
    sessions: &Arc<Sessions>,
) -> Result<usize> {
    let mut restored = 0;
    for file in dir.session_files()? {
        match restore_file(dir, &file, seal, queue, sessions) {
            Ok(()) => restored += 1,
            Err(err) => tracing::error!(
                file = %file.display(),
                "skipping a saved session that cannot be restored: {err:#}"
            ),
        }
    }
    tracing::info!(restored, "sessions restored from `state_dir`");
    Ok(restored)
}

fn restore_file(
    dir: &StateDir,
    file: &Path,
    seal: &SnapshotSeal,
    queue: &JobQueue<Job>,
    sessions: &Arc<Sessions>,
) -> Result<()> {
    let bytes = std::fs::read(file).context("cannot read it")?;
    let state = snapshot::decode(&bytes, seal).map_err(|e| anyhow!("{e}"))?;
    // Saves go to the id's own file: one named otherwise would be left behind, stale.
    if dir.file_of(&state.record.id) != file {
        bail!(
            "it holds session `{}`, whose file is {}",
            state.record.id,
            dir.file_of(&state.record.id).display()
        );
    }
    let reservation = sessions.reserve().map_err(api_error)?;
    let (reply, answer) = oneshot::channel();
    queue.push_control(Job::Restore {
        state: Box::new(state),
        reservation,
        reply,
    });
    answer
        .blocking_recv()
        .context("the model worker stopped while restoring it")?
        .map_err(api_error)
}

fn api_error(error: ApiError) -> anyhow::Error {
    anyhow!("{} ({})", error.message, error.code)
}
