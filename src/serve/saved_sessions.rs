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
    // Saves go to the key's own file: one named otherwise would be left behind, stale. Before
    // ids were scoped by token, the file of a session with an owner was named by its id.
    let own_file = dir.file_of(&state.record.key());
    let legacy = file == dir.file_of(&state.record.id) && file != own_file;
    if file != own_file && !legacy {
        bail!(
            "it holds session `{}`, whose file is {}",
            state.record.id,
            own_file.display()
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
        .map_err(api_error)?;
    if legacy {
        // Restoring saved it under its key: the old name would bring it back once deleted.
        std::fs::remove_file(file).context("cannot remove it after saving it under its key")?;
    }
    Ok(())
}

fn api_error(error: ApiError) -> anyhow::Error {
    anyhow!("{} ({})", error.message, error.code)
}
