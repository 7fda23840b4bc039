//! The one thread that owns the model and every session's model state (scene cache, track
//! queries). tch tensors are Send but not Sync, so all model work happens here, one job at a
//! time, in queue order; that order is also what makes each session's timesteps sequential.
//! With a `state_dir`, each answered timestep's session state is saved here too, before its
//! answer is sent (src/serve/persist).
use super::api::{FrameAnswer, Timings, TrackView};
use super::error::ApiError;
use super::metrics::Metrics;
use super::persist::snapshot::{self, ModelIdentity, SessionState};
use super::persist::state_dir::StateDir;
use super::queue::JobQueue;
use super::session::{Reservation, SessionRecord, Sessions};
use super::snapshot_api::session_exists;
use crate::geometry::Camera;
use crate::model::bev::BevGrid;
use crate::model::cylinder_codec::CylinderCodec;
use crate::model::{checkpoint, Architecture, Mcmot, SceneCache, SceneGeometry};
use crate::track::online::observe_batch;
use crate::track::stored_config::read_tracker_config;
use crate::track::{OnlineTracker, TrackerConfig, TrackerKind};
use anyhow::{Context, Result};
use axum::http::StatusCode;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tch::Tensor;
use tokio::sync::oneshot;

pub enum Job {
    Open {
        record: SessionRecord,
        area: [f64; 4],
        reservation: Reservation,
        reply: oneshot::Sender<Result<(), ApiError>>,
    },
    Step(StepJob),
    Close {
        session_id: String,
    },
    /// The session's state as snapshot bytes (`snapshot::encode`).
    Snapshot {
        session_id: String,
        reply: oneshot::Sender<Result<Vec<u8>, ApiError>>,
    },
    /// Recreates a session from a decoded snapshot, under its own id.
    Restore {
        state: Box<SessionState>,
        reservation: Reservation,
        reply: oneshot::Sender<Result<(), ApiError>>,
    },
}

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
    /// Where each session's state is saved after every answered timestep (`state_dir`).
    pub state_dir: Option<StateDir>,
}

/// Dynamic batching: up to `max_batch` queued timesteps of different sessions run as one
/// forward, waiting at most `max_delay` for them; a lone session never waits.
#[derive(Debug, Clone, Copy)]
pub struct Batching {
    pub max_batch: usize,
    pub max_delay: Duration,
}

impl Batching {
    pub const OFF: Batching = Batching {
        max_batch: 1,
        max_delay: Duration::ZERO,
    };
}

/// One job's tracks, model milliseconds and tracker milliseconds, or its error.
type StepAnswer = Result<(Vec<TrackView>, f64, f64), ApiError>;

/// One session's timestep, for the worker to run.
pub struct StepJob {
    pub session_id: String,
    pub timestep: i64,
    pub timestamp: Option<f64>,
    /// [V, 3, H, W] at the model's size, in the session's camera order.
    pub images: Tensor,
    pub decode_ms: f64,
    pub reply: oneshot::Sender<Result<FrameAnswer, ApiError>>,
}

/// What the HTTP side knows about the worker.
#[derive(Debug, Clone)]
pub struct WorkerStatus {
    pub model_name: String,
    /// [width, height] of the model's input images.
    pub model_image_size: [u32; 2],
    /// What snapshots are bound to: only a server of this model takes them.
    pub model_identity: ModelIdentity,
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

struct WorkerSession {
    cache: SceneCache,
    tracker: OnlineTracker,
    cameras: Arc<Vec<Camera>>,
    last_timestep: Option<i64>,
}

struct Worker {
    model: Mcmot,
    model_identity: ModelIdentity,
    state_dir: Option<StateDir>,
    batching: Batching,
    /// The sessions of the batch being run: closed if it panics.
    in_batch: Vec<String>,
    max_bev_cells: i64,
    tracker_kind: TrackerKind,
    tracker_config: TrackerConfig,
    sessions: HashMap<String, WorkerSession>,
    registry: Arc<Sessions>,
    metrics: Arc<Metrics>,
}

/// The sessions a job is about (a batch's others are in `Worker::in_batch`).
fn job_sessions(job: &Job) -> Vec<String> {
    match job {
        Job::Open { record, .. } => vec![record.id.clone()],
        Job::Restore { state, .. } => vec![state.record.id.clone()],
        Job::Step(StepJob { session_id, .. })
        | Job::Close { session_id }
        | Job::Snapshot { session_id, .. } => vec![session_id.clone()],
    }
}

impl WorkerSession {
    fn state(&self, record: SessionRecord) -> SessionState {
        SessionState {
            record,
            tracker: self.tracker.association().clone(),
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

/// Starts the worker and waits until it has loaded the model (or failed to).
pub fn spawn(
    settings: WorkerSettings,
    queue: Arc<JobQueue<Job>>,
    registry: Arc<Sessions>,
    metrics: Arc<Metrics>,
) -> Result<WorkerHandle> {
    let alive = Arc::new(AtomicBool::new(false));
    let (loaded_tx, loaded_rx) =
        std::sync::mpsc::sync_channel::<Result<(String, [u32; 2], ModelIdentity)>>(1);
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
            let config = worker.model.config();
            let _ = loaded_tx.send(Ok((
                config.name.clone(),
                config.image_size,
                worker.model_identity,
            )));
            worker.run(&queue);
        })
        .context("cannot start the model worker thread")?;
    let (model_name, model_image_size, model_identity) = loaded_rx
        .recv()
        .context("the model worker stopped while loading")??;
    Ok(WorkerHandle {
        status: WorkerStatus {
            model_name,
            model_image_size,
            model_identity,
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
    let model_identity = ModelIdentity::of_checkpoint(path)?;
    tracing::info!(
        model = %model.config().name,
        checkpoint = %path.display(),
        device = ?settings.device,
        precision = crate::model::precision::kind_name(settings.compute_kind),
        tracker = ?tracker_kind,
        "model loaded"
    );
    Ok(Worker {
        model,
        model_identity,
        state_dir: settings.state_dir,
        batching: settings.batching,
        in_batch: Vec::new(),
        max_bev_cells: settings.max_bev_cells,
        tracker_kind,
        tracker_config,
        sessions: HashMap::new(),
        registry,
        metrics,
    })
}

impl Worker {
    /// Runs every job; a job that panics is dropped unanswered (its client gets 500), the
    /// sessions it touched are closed (their state may be half-updated), and the worker goes
    /// on with the next job.
    fn run(mut self, queue: &JobQueue<Job>) {
        while let Some(job) = queue.pop() {
            let mut sessions = job_sessions(&job);
            let outcome =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.run_job(job, queue)));
            sessions.append(&mut self.in_batch);
            if outcome.is_err() {
                tracing::error!(
                    ?sessions,
                    "the model worker panicked on a job; closing its sessions"
                );
                self.metrics
                    .rejected_requests
                    .with_label_values(&["worker_failed"])
                    .inc();
                for id in &sessions {
                    self.close(id);
                    self.registry.remove(id);
                }
            }
        }
        tracing::info!("model worker stopped");
    }

    fn run_job(&mut self, job: Job, queue: &JobQueue<Job>) {
        match job {
            Job::Open {
                record,
                area,
                reservation,
                reply,
            } => {
                if reply.is_closed() {
                    self.skip_for_gone_client();
                    return;
                }
                let _ = reply.send(self.open(record, area, reservation));
            }
            Job::Step(first) => {
                let batch = self.gather_batch(first, queue);
                self.run_batch(batch);
            }
            Job::Close { session_id } => self.close(&session_id),
            Job::Snapshot { session_id, reply } => {
                let _ = reply.send(self.snapshot(&session_id));
            }
            Job::Restore {
                state,
                reservation,
                reply,
            } => {
                if reply.is_closed() {
                    self.skip_for_gone_client();
                    return;
                }
                let _ = reply.send(self.restore(*state, reservation));
            }
        }
    }

    /// Forgets the session, and its saved state with it.
    fn close(&mut self, id: &str) {
        self.sessions.remove(id);
        if let Some(dir) = &self.state_dir {
            if let Err(err) = dir.remove(id) {
                tracing::error!(session_id = %id, "{err:#}");
            }
        }
    }

    fn snapshot(&self, id: &str) -> Result<Vec<u8>, ApiError> {
        let session = self
            .sessions
            .get(id)
            .ok_or_else(|| ApiError::session_not_found(id))?;
        let record = self
            .registry
            .record(id)
            .ok_or_else(|| ApiError::session_not_found(id))?;
        Ok(snapshot::encode(
            &session.state(record),
            self.model_identity,
        ))
    }

    /// A session from a snapshot (already checked against this model): the scene cache is
    /// built again from its record's cameras and area, the association goes on from its state.
    fn restore(&mut self, state: SessionState, reservation: Reservation) -> Result<(), ApiError> {
        let id = state.record.id.clone();
        if self.sessions.contains_key(&id) || self.registry.record(&id).is_some() {
            return Err(session_exists(&id));
        }
        let kind = state.tracker.kind();
        if kind != self.tracker_kind {
            return Err(ApiError::invalid(
                "snapshot_foreign_tracker",
                "body",
                format!(
                    "the snapshot's session tracks with `{kind:?}`, this server with `{:?}` \
                     (`tracker_kind`)",
                    self.tracker_kind
                ),
            ));
        }
        let a = state.record.area;
        let area = [a.xmin, a.xmax, a.ymin, a.ymax];
        let (cache, codec) = self.prepare_scene(&state.record.cameras, area)?;
        let session = WorkerSession {
            cache,
            tracker: OnlineTracker::resume(state.tracker, codec),
            cameras: Arc::clone(&state.record.cameras),
            last_timestep: state.record.last_timestep,
        };
        // A session restored over HTTP must survive a restart from here on too.
        self.save(&session, state.record.clone())?;
        self.sessions.insert(id.clone(), session);
        tracing::info!(session_id = %id, last_timestep = ?state.record.last_timestep, "session restored");
        reservation.commit(state.record);
        Ok(())
    }

    /// `first` and the timesteps queued right behind it, one per session, in queue order.
    /// The batch never outgrows the open sessions, so a lone session never waits.
    fn gather_batch(&self, first: StepJob, queue: &JobQueue<Job>) -> Vec<StepJob> {
        let max_more = self
            .batching
            .max_batch
            .min(self.sessions.len())
            .saturating_sub(1);
        let mut in_batch = vec![first.session_id.clone()];
        let more = queue.pop_batch(max_more, self.batching.max_delay, |job| match job {
            Job::Step(step) if !in_batch.contains(&step.session_id) => {
                in_batch.push(step.session_id.clone());
                true
            }
            _ => false,
        });
        let mut batch = vec![first];
        batch.extend(more.into_iter().map(|job| match job {
            Job::Step(step) => step,
            _ => unreachable!("pop_batch takes timestep jobs only"),
        }));
        batch
    }

    /// Answers every job of the batch: those that can run share one model forward.
    fn run_batch(&mut self, batch: Vec<StepJob>) {
        let mut runnable = Vec::with_capacity(batch.len());
        for job in batch {
            if job.reply.is_closed() {
                self.skip_for_gone_client();
                continue;
            }
            match self.check_step(&job.session_id, job.timestep) {
                Ok(()) => runnable.push(job),
                Err(err) => {
                    let _ = job.reply.send(Err(err));
                }
            }
        }
        if runnable.is_empty() {
            return;
        }
        self.in_batch = runnable.iter().map(|j| j.session_id.clone()).collect();
        self.metrics.batch_size.observe(runnable.len() as f64);
        match self.step_batch(&runnable) {
            Ok(answers) => {
                for (job, answer) in runnable.into_iter().zip(answers) {
                    let _ = job
                        .reply
                        .send(answer.map(|(tracks, model, track)| FrameAnswer {
                            timestep: job.timestep,
                            timestamp: job.timestamp,
                            tracks,
                            timings_ms: Timings {
                                decode: job.decode_ms,
                                model,
                                track,
                            },
                        }));
                }
            }
            Err(err) => {
                for job in runnable {
                    let _ = job.reply.send(Err(err.clone()));
                }
            }
        }
        self.in_batch.clear();
    }

    fn skip_for_gone_client(&self) {
        self.metrics
            .rejected_requests
            .with_label_values(&["client_gone"])
            .inc();
        tracing::debug!("skipped a job whose client went away");
    }

    fn open(
        &mut self,
        record: SessionRecord,
        area: [f64; 4],
        reservation: Reservation,
    ) -> Result<(), ApiError> {
        let (cache, codec) = self.prepare_scene(&record.cameras, area)?;
        let tracker = OnlineTracker::new(self.tracker_config, codec);
        let session = WorkerSession {
            cache,
            tracker,
            cameras: Arc::clone(&record.cameras),
            last_timestep: None,
        };
        self.save(&session, record.clone())?;
        self.sessions.insert(record.id.clone(), session);
        tracing::info!(session_id = %record.id, cameras = record.cameras.len(), "session opened");
        reservation.commit(record);
        Ok(())
    }

    /// Saves the session's state to `state_dir`, if there is one; `record` is its public
    /// record as it is to be published.
    fn save(&self, session: &WorkerSession, record: SessionRecord) -> Result<(), ApiError> {
        let Some(dir) = &self.state_dir else {
            return Ok(());
        };
        let id = record.id.clone();
        let bytes = snapshot::encode(&session.state(record), self.model_identity);
        dir.save(&id, &bytes).map_err(|err| {
            tracing::error!(session_id = %id, "{err:#}");
            ApiError::new(
                StatusCode::INTERNAL_SERVER_ERROR,
                "state_not_saved",
                format!(
                    "the session's state could not be saved, so the request was not taken: {err:#}"
                ),
            )
        })
    }

    /// Saves a session after its timestep `timestep` gave `tracks` (not yet published).
    /// A session deleted meanwhile is not saved: its Close job is queued.
    fn save_step(&self, id: &str, timestep: i64, tracks: &[TrackView]) -> Result<(), ApiError> {
        if self.state_dir.is_none() {
            return Ok(());
        }
        let Some(mut record) = self.registry.record(id) else {
            return Ok(());
        };
        record.advance(timestep, tracks.to_vec());
        self.save(&self.sessions[id], record)
    }

    /// The model's cache and codec for a session's scene, refused (before anything large is
    /// allocated) where this service or model cannot take it.
    fn prepare_scene(
        &self,
        cameras: &[Camera],
        area: [f64; 4],
    ) -> Result<(SceneCache, CylinderCodec), ApiError> {
        let scene = SceneGeometry::new(cameras.to_vec(), area)
            .map_err(|e| ApiError::invalid("invalid_calibration", "cameras", e.to_string()))?;
        // Before anything is allocated for it: the grid's memory grows with its cells.
        if self.model.config().architecture == Architecture::Bev {
            let cell = self.model.config().bev().cell_size;
            let grid = BevGrid::new(area, cell);
            let cells = grid.rows.saturating_mul(grid.columns);
            if cells > self.max_bev_cells {
                return Err(ApiError::invalid(
                    "area_too_large",
                    "area",
                    format!(
                        "the area is {} x {} cells of {cell} m; this service takes at most {} \
                         cells (`max_bev_cells`)",
                        grid.columns, grid.rows, self.max_bev_cells
                    ),
                ));
            }
        }
        let cache = self.model.prepare(&scene).map_err(|e| {
            ApiError::invalid(
                "scene_unsupported",
                "cameras",
                format!("the served model cannot take this scene: {e:#}"),
            )
        })?;
        if cache
            .bev
            .as_ref()
            .is_some_and(|grid| grid.mask.sum(tch::Kind::Float).double_value(&[]) == 0.0)
        {
            return Err(ApiError::invalid(
                "area_not_seen",
                "cameras",
                "no camera sees any part of the area: check the calibration and the area",
            ));
        }
        Ok((cache, self.model.codec(&scene)))
    }

    /// Whether `timestep` may run for session `id` now.
    fn check_step(&self, id: &str, timestep: i64) -> Result<(), ApiError> {
        let session = self
            .sessions
            .get(id)
            .ok_or_else(|| ApiError::session_not_found(id))?;
        match session.last_timestep {
            Some(last) if timestep <= last => Err(ApiError::new(
                StatusCode::CONFLICT,
                "timestep_not_increasing",
                format!("timestep {timestep} is not after the session's last timestep {last}"),
            )
            .with_field("timestep")),
            _ => Ok(()),
        }
    }

    /// One timestep of each job's session (distinct sessions, checked), as one model forward:
    /// the same two moves as `OnlineTracker::step` (observe, apply), timed apart. A failure of
    /// the forward leaves every session as it was, and a failed tracker update its own session.
    /// Per job: tracks, model ms, tracker ms.
    fn step_batch(&mut self, jobs: &[StepJob]) -> Result<Vec<StepAnswer>, ApiError> {
        let start = Instant::now();
        let observations = {
            let inputs: Vec<_> = jobs
                .iter()
                .map(|job| {
                    let session = &self.sessions[&job.session_id];
                    (&session.tracker, &job.images, &session.cache)
                })
                .collect();
            observe_batch(&self.model, &inputs)
                .map_err(|e| ApiError::internal(format!("model step failed: {e:#}")))?
        };
        let model_ms = start.elapsed().as_secs_f64() * 1e3;
        let mut answers = Vec::with_capacity(jobs.len());
        for (job, observation) in jobs.iter().zip(&observations) {
            let track_start = Instant::now();
            let session = self
                .sessions
                .get_mut(&job.session_id)
                .expect("checked sessions stay open within a batch");
            // What a timestep whose state cannot be saved reverts to.
            let before = self
                .state_dir
                .is_some()
                .then(|| (session.tracker.clone(), session.last_timestep));
            if let Err(e) = session.tracker.apply(observation) {
                answers.push(Err(ApiError::internal(format!(
                    "tracker update failed: {e:#}"
                ))));
                continue;
            }
            session.last_timestep = Some(job.timestep);
            let tracks: Vec<TrackView> = session
                .tracker
                .tracks()
                .into_iter()
                .map(|t| TrackView::new(t, &session.cameras))
                .collect();
            if let Err(err) = self.save_step(&job.session_id, job.timestep, &tracks) {
                let session = self
                    .sessions
                    .get_mut(&job.session_id)
                    .expect("checked sessions stay open within a batch");
                if let Some((tracker, last_timestep)) = before {
                    session.tracker = tracker;
                    session.last_timestep = last_timestep;
                }
                answers.push(Err(err));
                continue;
            }
            let track_ms = track_start.elapsed().as_secs_f64() * 1e3;
            self.metrics
                .model_step_seconds
                .observe((model_ms + track_ms) / 1e3);
            self.registry
                .publish(&job.session_id, job.timestep, tracks.clone());
            self.metrics.timesteps.inc();
            answers.push(Ok((tracks, model_ms, track_ms)));
        }
        Ok(answers)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::SceneConfig;
    use crate::model::ModelConfig;
    use std::path::Path;
    use std::time::Duration;

    fn tiny_worker(registry: Arc<Sessions>, metrics: Arc<Metrics>) -> Worker {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let config = ModelConfig::from_file(&root.join("configs/model/tiny-bev.toml")).unwrap();
        Worker {
            model: Mcmot::new(config, tch::Device::Cpu).unwrap(),
            model_identity: ModelIdentity([0; 32]),
            state_dir: None,
            batching: Batching::OFF,
            in_batch: Vec::new(),
            max_bev_cells: 40_000,
            tracker_kind: TrackerKind::Queries,
            tracker_config: TrackerConfig::default_for(TrackerKind::Queries),
            sessions: HashMap::new(),
            registry,
            metrics,
        }
    }

    fn step(
        session_id: &str,
        timestep: i64,
    ) -> (Job, oneshot::Receiver<Result<FrameAnswer, ApiError>>) {
        let (reply, answer) = oneshot::channel();
        let job = Job::Step(StepJob {
            session_id: session_id.to_owned(),
            timestep,
            timestamp: None,
            images: Tensor::zeros([2, 3, 64, 96], (tch::Kind::Float, tch::Device::Cpu)),
            decode_ms: 0.0,
            reply,
        });
        (job, answer)
    }

    /// Queues the opening of session `id` on two WILDTRACK cameras at the tiny model's size.
    fn open(
        queue: &JobQueue<Job>,
        registry: &Arc<Sessions>,
        id: &str,
    ) -> oneshot::Receiver<Result<(), ApiError>> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let scene = SceneConfig::read(&root.join("configs/scenes/wildtrack.toml")).unwrap();
        let cameras: Vec<Camera> = scene
            .load_cameras(&scene.calibration_root().unwrap())
            .unwrap()[..2]
            .iter()
            .map(|c| c.scaled_to(96, 64))
            .collect();
        let a = scene.area;
        let (reply, opened) = oneshot::channel();
        queue.push_control(Job::Open {
            record: SessionRecord::new(id.into(), None, cameras, a),
            area: [a.xmin, a.xmax, a.ymin, a.ymax],
            reservation: registry.reserve().unwrap(),
            reply,
        });
        opened
    }

    /// Every answer of a run of the worker over a queue of two sessions' timesteps, in order.
    /// The model's weights are copied from `weights`: torch's seed is shared by every test
    /// thread, so two seeded inits need not agree.
    fn answers_with(
        batching: Batching,
        weights: &tch::nn::VarStore,
    ) -> (Vec<Result<FrameAnswer, ApiError>>, Arc<Metrics>) {
        let metrics = Arc::new(Metrics::new());
        let registry = Arc::new(Sessions::new(
            4,
            Duration::from_secs(60),
            Arc::clone(&metrics),
        ));
        let queue = JobQueue::new(8, Arc::clone(&metrics));
        let opened = [open(&queue, &registry, "a"), open(&queue, &registry, "b")];
        let mut answers = Vec::new();
        // b's second timestep 0 must be refused; a's timestep 1 waits behind a's timestep 0.
        for (id, timestep) in [("a", 0), ("b", 0), ("a", 1), ("b", 0), ("b", 1)] {
            let (job, answer) = step(id, timestep);
            queue.push_control(job);
            answers.push(answer);
        }
        queue.close();
        let mut worker = tiny_worker(Arc::clone(&registry), Arc::clone(&metrics));
        worker.model.var_store_mut().copy(weights).unwrap();
        worker.batching = batching;
        worker.run(&queue);
        for o in opened {
            o.blocking_recv().unwrap().unwrap();
        }
        let answers = answers
            .into_iter()
            .map(|a| a.blocking_recv().unwrap())
            .collect();
        (answers, metrics)
    }

    #[test]
    fn queued_timesteps_of_different_sessions_run_as_one_batch_with_the_same_answers() {
        let batching = Batching {
            max_batch: 8,
            max_delay: Duration::ZERO,
        };
        let weights = tiny_worker(
            Arc::new(Sessions::new(
                1,
                Duration::from_secs(1),
                Arc::new(Metrics::new()),
            )),
            Arc::new(Metrics::new()),
        )
        .model;
        let (batched, metrics) = answers_with(batching, weights.var_store());
        let (alone, _) = answers_with(Batching::OFF, weights.var_store());
        for (i, (b, a)) in batched.iter().zip(&alone).enumerate() {
            match (b, a) {
                (Ok(b), Ok(a)) => {
                    assert_eq!(b.timestep, a.timestep);
                    assert_eq!(b.tracks, a.tracks, "answer {i}");
                }
                (Err(b), Err(a)) => assert_eq!(b, a),
                _ => panic!("answer {i}: batched {b:?}, alone {a:?}"),
            }
        }
        assert!(batched[3].is_err(), "a repeated timestep is refused");
        // [a0, b0], then [a1] (a's next step never joins a's own batch), then [b1].
        assert_eq!(metrics.batch_size.get_sample_count(), 3);
        assert_eq!(metrics.batch_size.get_sample_sum(), 4.0);
    }

    #[test]
    fn a_job_whose_client_went_away_is_skipped_and_changes_nothing() {
        let metrics = Arc::new(Metrics::new());
        let registry = Arc::new(Sessions::new(
            4,
            Duration::from_secs(60),
            Arc::clone(&metrics),
        ));
        let queue = JobQueue::new(8, Arc::clone(&metrics));
        let opened = open(&queue, &registry, "s");
        let (gone, dropped) = step("s", 0);
        drop(dropped);
        queue.push_control(gone);
        let (answered, answer) = step("s", 0);
        queue.push_control(answered);
        queue.close();
        tiny_worker(Arc::clone(&registry), Arc::clone(&metrics)).run(&queue);

        opened.blocking_recv().unwrap().unwrap();
        let answer = answer.blocking_recv().unwrap();
        assert!(
            answer.is_ok(),
            "timestep 0 is still new after the skipped job: {answer:?}"
        );
        assert_eq!(
            metrics
                .rejected_requests
                .with_label_values(&["client_gone"])
                .get(),
            1
        );
        assert_eq!(registry.info("s").unwrap().frames_processed, 1);
    }
}
