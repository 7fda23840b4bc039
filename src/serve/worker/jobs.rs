//! What the worker is asked to do, and where each job's answer goes.
use crate::serve::error::ApiError;
use crate::serve::persist::snapshot::SessionState;
use crate::serve::session_registry::{AnsweredStep, Reservation, SessionRecord, StoredAnswer};
use crate::serve::wire::{FrameAnswer, Timings, TrackView};
use tch::Tensor;
use tokio::sync::oneshot;

/// Where a job's answer goes: the request that queued the job waits on the other end.
pub type Reply<T> = oneshot::Sender<Result<T, ApiError>>;

pub enum Job {
    Open {
        record: Box<SessionRecord>,
        reservation: Reservation,
        reply: Reply<()>,
    },
    Step(StepJob),
    /// The worker lets the session go (it was idle); its saved state goes only where it is
    /// this node's own (`Persistence::release`).
    Close {
        key: String,
    },
    /// A client deletes the session: its saved state first, then the session.
    Delete {
        key: String,
        reply: Reply<()>,
    },
    /// The session's state as snapshot bytes (`snapshot::encode`).
    Snapshot {
        key: String,
        reply: Reply<Vec<u8>>,
    },
    /// Recreates a session from a decoded snapshot, under its own id.
    Restore {
        state: Box<SessionState>,
        reservation: Reservation,
        reply: Reply<()>,
    },
    /// A session's newest state, read from the session store, in place of this worker's copy
    /// (if it has one, then `reservation` is `None`).
    Adopt {
        state: Box<SessionState>,
        reservation: Option<Reservation>,
        reply: Reply<()>,
    },
}

impl Job {
    /// The keys of the sessions this job is about (a batch's others are in
    /// `Worker::in_batch`).
    pub fn sessions(&self) -> Vec<String> {
        match self {
            Job::Open { record, .. } => vec![record.key()],
            Job::Restore { state, .. } | Job::Adopt { state, .. } => vec![state.record.key()],
            Job::Step(StepJob { key, .. })
            | Job::Close { key }
            | Job::Delete { key, .. }
            | Job::Snapshot { key, .. } => vec![key.clone()],
        }
    }
}

/// One session's timestep, for the worker to run.
pub struct StepJob {
    /// The session's key (`session_key`).
    pub key: String,
    /// What makes a retry of this request recognizable (`frames_digest`).
    pub request_digest: String,
    pub timestep: i64,
    pub timestamp: Option<f64>,
    /// The indices of the session's cameras the timestep has images of, increasing.
    pub cameras: Vec<usize>,
    /// Their ids, for the answer.
    pub cameras_used: Vec<String>,
    /// Whether that is fewer than the session has.
    pub missing_cameras: bool,
    /// [V', 3, H, W] at the model's size, one per entry of `cameras`, in that order.
    pub images: Tensor,
    pub decode_ms: f64,
    pub reply: Reply<FrameAnswer>,
}

impl StepJob {
    /// What the session keeps of this timestep once answered.
    pub fn answered(&self) -> AnsweredStep {
        AnsweredStep {
            timestep: self.timestep,
            timestamp: self.timestamp,
            missing_cameras: self.missing_cameras,
        }
    }

    /// The answer to this job, once the model and the tracker gave `tracks`, in the times
    /// given; kept with the request's digest.
    pub fn answer_with(
        &self,
        tracks: Vec<TrackView>,
        model_ms: f64,
        track_ms: f64,
    ) -> StoredAnswer {
        StoredAnswer {
            request_digest: self.request_digest.clone(),
            answer: FrameAnswer {
                timestep: self.timestep,
                timestamp: self.timestamp,
                cameras_used: self.cameras_used.clone(),
                tracks,
                timings_ms: Timings {
                    decode: self.decode_ms,
                    model: model_ms,
                    track: track_ms,
                },
            },
        }
    }
}
