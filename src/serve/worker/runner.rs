//! The worker's loop: each job in queue order, timesteps batched, a panicking job contained.
use super::batching::Batching;
use super::jobs::{Job, Reply, StepJob};
use super::model_sessions::{ModelSession, ModelSessions};
use super::persistence::Persistence;
use crate::serve::error::ApiError;
use crate::serve::metrics::Metrics;
use crate::serve::persist::snapshot::SessionState;
use crate::serve::queue::JobQueue;
use crate::serve::session_key::public_id;
use crate::serve::session_registry::{Reservation, SessionRecord, Sessions, StoredAnswer};
use crate::serve::wire::FrameAnswer;
use crate::track::online::Observation;
use crate::track::Elapsed;
use std::sync::Arc;
use std::time::Instant;

pub struct Worker {
    models: ModelSessions,
    persistence: Persistence,
    batching: Batching,
    /// The sessions of the batch being run: closed if it panics.
    in_batch: Vec<String>,
    registry: Arc<Sessions>,
    metrics: Arc<Metrics>,
}

impl Worker {
    pub fn new(
        models: ModelSessions,
        persistence: Persistence,
        batching: Batching,
        registry: Arc<Sessions>,
        metrics: Arc<Metrics>,
    ) -> Self {
        Self {
            models,
            persistence,
            batching,
            in_batch: Vec::new(),
            registry,
            metrics,
        }
    }

    pub fn models(&self) -> &ModelSessions {
        &self.models
    }

    pub fn persistence(&self) -> &Persistence {
        &self.persistence
    }

    /// Runs every job; a job that panics is dropped unanswered (its client gets 500), the
    /// sessions it touched are closed (their state may be half-updated), and the worker goes
    /// on with the next job.
    pub fn run(mut self, queue: &JobQueue<Job>) {
        while let Some(job) = queue.pop() {
            let mut sessions = job.sessions();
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
                for key in &sessions {
                    self.close(key);
                    self.registry.remove(key);
                }
            }
        }
        tracing::info!("model worker stopped");
    }

    fn run_job(&mut self, job: Job, queue: &JobQueue<Job>) {
        match job {
            Job::Open {
                record,
                reservation,
                reply,
            } => self.answer_unless_gone(reply, |worker| worker.open(*record, reservation)),
            Job::Step(first) => {
                let batch = self.batching.gather(first, queue, self.models.len());
                self.run_batch(batch);
            }
            Job::Close { key } => self.close(&key),
            Job::Delete { key, reply } => {
                let _ = reply.send(self.delete(&key));
            }
            Job::Snapshot { key, reply } => {
                let _ = reply.send(self.snapshot(&key));
            }
            Job::Restore {
                state,
                reservation,
                reply,
            } => self.answer_unless_gone(reply, |worker| worker.restore(*state, reservation)),
            Job::Adopt {
                state,
                reservation,
                reply,
            } => {
                let _ = reply.send(self.adopt(*state, reservation));
            }
        }
    }

    /// Does `work` and sends its answer, unless the client that asked has already gone away:
    /// then nothing is opened that nobody would know of.
    fn answer_unless_gone<T>(
        &mut self,
        reply: Reply<T>,
        work: impl FnOnce(&mut Self) -> Result<T, ApiError>,
    ) {
        if reply.is_closed() {
            self.skip_for_gone_client();
            return;
        }
        let _ = reply.send(work(self));
    }

    fn skip_for_gone_client(&self) {
        self.metrics
            .rejected_requests
            .with_label_values(&["client_gone"])
            .inc();
        tracing::debug!("skipped a job whose client went away");
    }

    fn open(&mut self, record: SessionRecord, reservation: Reservation) -> Result<(), ApiError> {
        let key = record.key();
        if self.models.contains(&key) {
            return Err(ApiError::session_exists(&record.id));
        }
        let session = self.models.open(&record.cameras, record.area)?;
        self.persistence.create(&session, record.clone())?;
        self.models.insert(key, session);
        tracing::info!(session_id = %record.id, cameras = record.cameras.len(), "session opened");
        reservation.commit(record);
        Ok(())
    }

    /// A session from a snapshot, under its own id, which must not be open.
    fn restore(&mut self, state: SessionState, reservation: Reservation) -> Result<(), ApiError> {
        let key = state.record.key();
        if self.models.contains(&key) || self.registry.record(&key).is_some() {
            return Err(ApiError::session_exists(&state.record.id));
        }
        let (record, session) = self.resume(state)?;
        // A session restored over HTTP must survive a restart from here on too.
        self.persistence.create(&session, record.clone())?;
        self.models.insert(key, session);
        tracing::info!(session_id = %record.id, last_timestep = ?record.last_timestep, "session restored");
        reservation.commit(record);
        Ok(())
    }

    /// The session store's newest state of a session, in place of this worker's copy (if
    /// any): nothing is written, the store has it already.
    fn adopt(
        &mut self,
        state: SessionState,
        reservation: Option<Reservation>,
    ) -> Result<(), ApiError> {
        let (record, session) = self.resume(state)?;
        self.models.insert(record.key(), session);
        tracing::info!(session_id = %record.id, last_timestep = ?record.last_timestep, "session loaded from the store");
        match reservation {
            Some(reservation) => reservation.commit(record),
            None => self.registry.replace(record),
        }
        Ok(())
    }

    /// A snapshot's session made again for the served model: its record and model state.
    fn resume(&self, state: SessionState) -> Result<(SessionRecord, ModelSession), ApiError> {
        let SessionState {
            record,
            tracker,
            motion,
        } = state;
        let session = self.models.resume(&record, tracker, motion)?;
        Ok((record, session))
    }

    /// Lets the session go here (`Persistence::release`).
    fn close(&mut self, key: &str) {
        self.models.remove(key);
        self.persistence.release(key);
    }

    /// Deletes the session's saved state, then the session; if the state stays, so does the
    /// session.
    fn delete(&mut self, key: &str) -> Result<(), ApiError> {
        if !self.models.contains(key) {
            return Err(ApiError::session_not_found(public_id(key)));
        }
        self.persistence.forget(key)?;
        self.models.remove(key);
        Ok(())
    }

    fn snapshot(&self, key: &str) -> Result<Vec<u8>, ApiError> {
        let not_found = || ApiError::session_not_found(public_id(key));
        let session = self.models.get(key).ok_or_else(not_found)?;
        let record = self.registry.record(key).ok_or_else(not_found)?;
        self.persistence.snapshot(session, record)
    }

    /// Answers every job of the batch: those that can run share one model forward.
    fn run_batch(&mut self, batch: Vec<StepJob>) {
        let mut runnable = Vec::with_capacity(batch.len());
        for job in batch {
            if job.reply.is_closed() {
                self.skip_for_gone_client();
                continue;
            }
            match self.check_step(&job) {
                Ok(elapsed) => runnable.push((job, elapsed)),
                Err(err) => {
                    let _ = job.reply.send(Err(err));
                }
            }
        }
        if runnable.is_empty() {
            return;
        }
        self.in_batch = runnable.iter().map(|(j, _)| j.key.clone()).collect();
        self.metrics.batch_size.observe(runnable.len() as f64);
        match self.step_batch(&runnable) {
            Ok(outcomes) => {
                for ((job, _), outcome) in runnable.into_iter().zip(outcomes) {
                    let _ = job.reply.send(outcome);
                }
            }
            Err(err) => {
                for (job, _) in runnable {
                    let _ = job.reply.send(Err(err.clone()));
                }
            }
        }
        self.in_batch.clear();
    }

    /// Whether the job's timestep may run for its session now: its timesteps increase, and
    /// so do its timestamps once it sends them, counted from the last the registry published.
    /// The interval since that one, for the tracker.
    fn check_step(&self, job: &StepJob) -> Result<Elapsed, ApiError> {
        let id = &job.key;
        if !self.models.contains(id) {
            return Err(ApiError::session_not_found(public_id(id)));
        }
        if let Some(last) = self.registry.last_timestep(id) {
            if job.timestep <= last {
                return Err(ApiError::timestep_not_increasing(job.timestep, last));
            }
        }
        let dt = self.models.tracker_config().dt();
        Elapsed::between(self.registry.last_timestamp(id), job.timestamp, dt)
            .map_err(ApiError::from_clock)
    }

    /// One timestep of each job's session (distinct sessions, checked), as one model forward:
    /// the same two moves as `OnlineTracker::step` (observe, apply), timed apart. A failure of
    /// the forward leaves every session as it was, and a failed tracker update its own session.
    fn step_batch(
        &mut self,
        jobs: &[(StepJob, Elapsed)],
    ) -> Result<Vec<Result<FrameAnswer, ApiError>>, ApiError> {
        let start = Instant::now();
        let observations = self.models.observe(jobs)?;
        let model_ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(jobs
            .iter()
            .zip(&observations)
            .map(|((job, _), observation)| self.apply_step(job, observation, model_ms))
            .collect())
    }

    /// Updates the job's session with the model's observation, saves and publishes it.
    fn apply_step(
        &mut self,
        job: &StepJob,
        observation: &Observation,
        model_ms: f64,
    ) -> Result<FrameAnswer, ApiError> {
        let track_start = Instant::now();
        let key = &job.key;
        let session = self
            .models
            .get_mut(key)
            .ok_or_else(|| ApiError::session_not_found(public_id(key)))?;
        // What a timestep whose state cannot be saved reverts to.
        let before = self
            .persistence
            .is_durable()
            .then(|| session.tracker.clone());
        session
            .tracker
            .apply(observation)
            .map_err(|e| ApiError::internal(format!("tracker update failed: {e:#}")))?;
        let track_ms = track_start.elapsed().as_secs_f64() * 1e3;
        let answer = job.answer_with(session.tracks(), model_ms, track_ms);
        if let Err(err) = self.save_step(job, &answer) {
            if let (Some(tracker), Some(session)) = (before, self.models.get_mut(key)) {
                session.tracker = tracker;
            }
            if err.code == "session_moved" {
                // This copy is stale: the next request loads the newest state.
                self.models.remove(key);
                self.registry.remove(key);
            }
            return Err(err);
        }
        self.metrics
            .model_step_seconds
            .observe((model_ms + track_ms) / 1e3);
        self.registry.publish(key, &job.answered(), answer.clone());
        self.metrics.timesteps.inc();
        if job.missing_cameras {
            self.metrics.missing_camera_frames.inc();
        }
        Ok(answer.answer)
    }

    /// Saves a session after its timestep `job` gave `answer` (not yet published).
    /// A session deleted meanwhile is not saved: its Close job is queued.
    fn save_step(&self, job: &StepJob, answer: &StoredAnswer) -> Result<(), ApiError> {
        if !self.persistence.is_durable() {
            return Ok(());
        }
        let Some(mut record) = self.registry.record(&job.key) else {
            return Ok(());
        };
        let Some(session) = self.models.get(&job.key) else {
            return Ok(());
        };
        record.advance(&job.answered(), answer.clone());
        self.persistence.commit(session, record)
    }
}
