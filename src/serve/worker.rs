//! The one thread that owns the model and every session's model state (scene cache, track
//! queries). tch tensors are Send but not Sync, so all model work happens here, one job at a
//! time, in queue order; that order is also what makes each session's timesteps sequential.
use super::api::{FrameAnswer, Timings, TrackView};
use super::error::ApiError;
use super::metrics::Metrics;
use super::queue::JobQueue;
use super::session::{Reservation, SessionRecord, Sessions};
use crate::geometry::Camera;
use crate::model::{checkpoint, Mcmot, SceneCache, SceneGeometry};
use crate::track::stored_config::read_tracker_config;
use crate::track::{OnlineTracker, TrackerConfig, TrackerKind};
use anyhow::{Context, Result};
use axum::http::StatusCode;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;
use tch::Tensor;
use tokio::sync::oneshot;

pub enum Job {
    Open {
        record: SessionRecord,
        area: [f64; 4],
        reservation: Reservation,
        reply: oneshot::Sender<Result<(), ApiError>>,
    },
    Step {
        session_id: String,
        timestep: i64,
        timestamp: Option<f64>,
        /// [V, 3, H, W] at the model's size, in the session's camera order.
        images: Tensor,
        decode_ms: f64,
        reply: oneshot::Sender<Result<FrameAnswer, ApiError>>,
    },
    Close {
        session_id: String,
    },
}

/// Where the worker's settings come from.
pub struct WorkerSettings {
    pub checkpoint: PathBuf,
    pub tracker_kind: TrackerKind,
    /// Applied over the checkpoint's stored thresholds.
    pub tracker: Box<dyn Fn(TrackerConfig) -> Result<TrackerConfig> + Send>,
    pub torch_threads: i32,
}

/// What the HTTP side knows about the worker.
#[derive(Debug, Clone)]
pub struct WorkerStatus {
    pub model_name: String,
    /// [width, height] of the model's input images.
    pub model_image_size: [u32; 2],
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
    tracker_kind: TrackerKind,
    tracker_config: TrackerConfig,
    sessions: HashMap<String, WorkerSession>,
    registry: Arc<Sessions>,
    metrics: Arc<Metrics>,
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
    let (loaded_tx, loaded_rx) = std::sync::mpsc::sync_channel::<Result<(String, [u32; 2])>>(1);
    let thread_alive = Arc::clone(&alive);
    let thread = std::thread::Builder::new()
        .name("model-worker".into())
        .spawn(move || {
            let _guard = AliveGuard(Arc::clone(&thread_alive));
            tch::set_num_threads(settings.torch_threads);
            let worker = match load(&settings, registry, metrics) {
                Ok(worker) => worker,
                Err(err) => {
                    let _ = loaded_tx.send(Err(err));
                    return;
                }
            };
            thread_alive.store(true, Ordering::SeqCst);
            let config = worker.model.config();
            let _ = loaded_tx.send(Ok((config.name.clone(), config.image_size)));
            worker.run(&queue);
        })
        .context("cannot start the model worker thread")?;
    let (model_name, model_image_size) = loaded_rx
        .recv()
        .context("the model worker stopped while loading")??;
    Ok(WorkerHandle {
        status: WorkerStatus {
            model_name,
            model_image_size,
            alive,
        },
        thread,
    })
}

fn load(
    settings: &WorkerSettings,
    registry: Arc<Sessions>,
    metrics: Arc<Metrics>,
) -> Result<Worker> {
    let path = &settings.checkpoint;
    let model = checkpoint::load_for_inference(path, tch::Device::Cpu)
        .with_context(|| format!("cannot load model {}", path.display()))?;
    settings.tracker_kind.check_model(model.config())?;
    let tracker_config = (settings.tracker)(read_tracker_config(path)?)?;
    tracing::info!(model = %model.config().name, checkpoint = %path.display(), "model loaded");
    Ok(Worker {
        model,
        tracker_kind: settings.tracker_kind,
        tracker_config,
        sessions: HashMap::new(),
        registry,
        metrics,
    })
}

impl Worker {
    fn run(mut self, queue: &JobQueue<Job>) {
        while let Some(job) = queue.pop() {
            match job {
                Job::Open {
                    record,
                    area,
                    reservation,
                    reply,
                } => {
                    if reply.is_closed() {
                        self.skip_for_gone_client();
                        continue;
                    }
                    let _ = reply.send(self.open(record, area, reservation));
                }
                Job::Step {
                    session_id,
                    timestep,
                    timestamp,
                    images,
                    decode_ms,
                    reply,
                } => {
                    if reply.is_closed() {
                        self.skip_for_gone_client();
                        continue;
                    }
                    let answer =
                        self.step(&session_id, timestep, &images)
                            .map(|(tracks, model, track)| FrameAnswer {
                                timestep,
                                timestamp,
                                tracks,
                                timings_ms: Timings {
                                    decode: decode_ms,
                                    model,
                                    track,
                                },
                            });
                    let _ = reply.send(answer);
                }
                Job::Close { session_id } => {
                    self.sessions.remove(&session_id);
                }
            }
        }
        tracing::info!("model worker stopped");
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
        let scene = SceneGeometry::new(record.cameras.to_vec(), area)
            .map_err(|e| ApiError::invalid("invalid_calibration", "cameras", e.to_string()))?;
        let cache = self.model.prepare(&scene).map_err(|e| {
            ApiError::invalid(
                "scene_unsupported",
                "cameras",
                format!("the served model cannot take this scene: {e:#}"),
            )
        })?;
        let tracker = OnlineTracker::new(
            self.tracker_kind,
            self.tracker_config,
            self.model.codec(&scene),
        );
        self.sessions.insert(
            record.id.clone(),
            WorkerSession {
                cache,
                tracker,
                cameras: Arc::clone(&record.cameras),
                last_timestep: None,
            },
        );
        tracing::info!(session_id = %record.id, cameras = record.cameras.len(), "session opened");
        reservation.commit(record);
        Ok(())
    }

    /// One timestep of one session: the same two moves as `OnlineTracker::step` (observe,
    /// apply), timed apart. Any failure leaves the session as it was.
    fn step(
        &mut self,
        id: &str,
        timestep: i64,
        images: &Tensor,
    ) -> Result<(Vec<TrackView>, f64, f64), ApiError> {
        let session = self
            .sessions
            .get_mut(id)
            .ok_or_else(|| ApiError::session_not_found(id))?;
        if let Some(last) = session.last_timestep {
            if timestep <= last {
                return Err(ApiError::new(
                    StatusCode::CONFLICT,
                    "timestep_not_increasing",
                    format!("timestep {timestep} is not after the session's last timestep {last}"),
                )
                .with_field("timestep"));
            }
        }
        let start = Instant::now();
        let observation = session
            .tracker
            .observe(&self.model, images, &session.cache)
            .map_err(|e| ApiError::internal(format!("model step failed: {e:#}")))?;
        session
            .tracker
            .apply(&observation)
            .map_err(|e| ApiError::internal(format!("tracker update failed: {e:#}")))?;
        let model_elapsed = start.elapsed();
        self.metrics
            .model_step_seconds
            .observe(model_elapsed.as_secs_f64());
        session.last_timestep = Some(timestep);
        let track_start = Instant::now();
        let tracks: Vec<TrackView> = session
            .tracker
            .tracks()
            .into_iter()
            .map(|t| TrackView::new(t, &session.cameras))
            .collect();
        let track_ms = track_start.elapsed().as_secs_f64() * 1e3;
        self.registry.publish(id, timestep, tracks.clone());
        Ok((tracks, model_elapsed.as_secs_f64() * 1e3, track_ms))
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
            tracker_kind: TrackerKind::Queries,
            tracker_config: TrackerConfig::default(),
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
        let job = Job::Step {
            session_id: session_id.to_owned(),
            timestep,
            timestamp: None,
            images: Tensor::zeros([2, 3, 64, 96], (tch::Kind::Float, tch::Device::Cpu)),
            decode_ms: 0.0,
            reply,
        };
        (job, answer)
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
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let scene = SceneConfig::read(&root.join("configs/scenes/wildtrack.toml")).unwrap();
        let cameras: Vec<Camera> = scene
            .load_cameras(&scene.calibration_root().unwrap())
            .unwrap()[..2]
            .iter()
            .map(|c| c.scaled_to(96, 64))
            .collect();
        let record = SessionRecord::new("s".into(), None, cameras);
        let a = scene.area;
        let (reply, opened) = oneshot::channel();
        queue.push_control(Job::Open {
            record,
            area: [a.xmin, a.xmax, a.ymin, a.ymax],
            reservation: registry.reserve().unwrap(),
            reply,
        });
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
