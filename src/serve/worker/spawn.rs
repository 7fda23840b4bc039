//! Starting the worker thread: the model loaded, what the HTTP side may know of it, and a
//! flag that says whether the thread still runs.
use super::batching::Batching;
use super::jobs::Job;
use super::model_sessions::ModelSessions;
use super::persistence::{Durability, Persistence};
use super::runner::Worker;
use crate::model::checkpoint;
use crate::serve::metrics::Metrics;
use crate::serve::persist::seal::{SnapshotKey, SnapshotSeal};
use crate::serve::persist::snapshot::ModelIdentity;
use crate::serve::queue::JobQueue;
use crate::serve::session_registry::Sessions;
use crate::track::stored_config::read_tracker_config;
use crate::track::{TrackerConfig, TrackerKind};
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

/// Where the worker's settings come from.
pub struct WorkerSettings {
    pub checkpoint: PathBuf,
    /// `None`: the kind the checkpoint was tuned for.
    pub tracker_kind: Option<TrackerKind>,
    /// Applied over the checkpoint's stored thresholds.
    pub tracker: Box<dyn Fn(TrackerConfig) -> Result<TrackerConfig> + Send>,
    pub torch_threads: i32,
    pub device: tch::Device,
    /// What the heavy layers compute in (`Precision::resolve`).
    pub compute_kind: tch::Kind,
    pub batching: Batching,
    /// A session's BEV grid may have at most this many cells (`max_bev_cells`).
    pub max_bev_cells: i64,
    /// Where each session's state is saved after every answered timestep (`state_dir`,
    /// `state_store`).
    pub durability: Durability,
    /// What snapshots are signed with (`snapshot_key`).
    pub snapshot_key: Option<SnapshotKey>,
}

/// What the HTTP side knows about the worker.
#[derive(Debug, Clone)]
pub struct WorkerStatus {
    pub model_name: String,
    /// [width, height] of the model's input images.
    pub model_image_size: [u32; 2],
    /// What snapshots are bound to: only a server of this model (and key) takes them.
    pub snapshot_seal: SnapshotSeal,
    alive: Arc<AtomicBool>,
}

impl WorkerStatus {
    pub fn is_alive(&self) -> bool {
        self.alive.load(Ordering::SeqCst)
    }
}

pub struct WorkerHandle {
    pub status: WorkerStatus,
    thread: JoinHandle<()>,
}

impl WorkerHandle {
    /// Waits for the worker to drain its (closed) queue.
    pub fn join(self) {
        if self.thread.join().is_err() {
            tracing::error!("the model worker panicked");
        }
    }
}

/// Clears the alive flag however the thread ends.
struct AliveGuard(Arc<AtomicBool>);

impl Drop for AliveGuard {
    fn drop(&mut self) {
        self.0.store(false, Ordering::SeqCst);
    }
}

/// What the loaded worker reports before it takes jobs.
struct Loaded {
    model_name: String,
    model_image_size: [u32; 2],
    snapshot_seal: SnapshotSeal,
}

/// Starts the worker and waits until it has loaded the model (or failed to).
pub fn spawn(
    settings: WorkerSettings,
    queue: Arc<JobQueue<Job>>,
    registry: Arc<Sessions>,
    metrics: Arc<Metrics>,
) -> Result<WorkerHandle> {
    let alive = Arc::new(AtomicBool::new(false));
    let (loaded_tx, loaded_rx) = std::sync::mpsc::sync_channel::<Result<Loaded>>(1);
    let thread_alive = Arc::clone(&alive);
    let thread = std::thread::Builder::new()
        .name("model-worker".into())
        .spawn(move || {
            let _guard = AliveGuard(Arc::clone(&thread_alive));
            tch::set_num_threads(settings.torch_threads);
            let worker = match load(settings, registry, metrics) {
                Ok(worker) => worker,
                Err(err) => {
                    let _ = loaded_tx.send(Err(err));
                    return;
                }
            };
            thread_alive.store(true, Ordering::SeqCst);
            let config = worker.models().model().config();
            let _ = loaded_tx.send(Ok(Loaded {
                model_name: config.name.clone(),
                model_image_size: config.image_size,
                snapshot_seal: worker.persistence().seal().clone(),
            }));
            worker.run(&queue);
        })
        .context("cannot start the model worker thread")?;
    let loaded = loaded_rx
        .recv()
        .context("the model worker stopped while loading")??;
    Ok(WorkerHandle {
        status: WorkerStatus {
            model_name: loaded.model_name,
            model_image_size: loaded.model_image_size,
            snapshot_seal: loaded.snapshot_seal,
            alive,
        },
        thread,
    })
}

fn load(
    settings: WorkerSettings,
    registry: Arc<Sessions>,
    metrics: Arc<Metrics>,
) -> Result<Worker> {
    let path = &settings.checkpoint;
    let model = checkpoint::load_for_inference(path, settings.device, settings.compute_kind)
        .with_context(|| format!("cannot load model {}", path.display()))?;
    let tracker_config = (settings.tracker)(read_tracker_config(path, settings.tracker_kind)?)?;
    let tracker_kind = tracker_config.kind();
    tracker_kind.check_model(model.config())?;
    let seal = SnapshotSeal {
        model: ModelIdentity::of_checkpoint(path)?,
        key: settings.snapshot_key,
    };
    tracing::info!(
        model = %model.config().name,
        checkpoint = %path.display(),
        device = ?settings.device,
        precision = crate::model::precision::kind_name(settings.compute_kind),
        tracker = ?tracker_kind,
        "model loaded"
    );
    Ok(Worker::new(
        ModelSessions::new(model, tracker_config, settings.max_bev_cells),
        Persistence::new(settings.durability, seal),
        settings.batching,
        registry,
        metrics,
    ))
}
