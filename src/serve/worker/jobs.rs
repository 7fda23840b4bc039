//! What the worker is asked to do, and where each job's answer goes.
use crate::serve::error::ApiError;
use crate::serve::persist::snapshot::SessionState;
use crate::serve::session_registry::AnsweredStep;
use crate::serve::session_registry::{Reservation, SessionRecord};
use crate::serve::wire::{FrameAnswer, Timings, TrackView};
use tch::Tensor;
use tokio::sync::oneshot;

/// Where a job's answer goes: the request that queued the job waits on the other end.
pub type Reply<T> = oneshot::Sender<Result<T, ApiError>>;

pub enum Job {
    Open {
        record: SessionRecord,
        reservation: Reservation,
        reply: Reply<()>,
    },
    Step(StepJob),
    Close {
        session_id: String,
    },
    /// The session's state as snapshot bytes (`snapshot::encode`).
    Snapshot {
        session_id: String,
        reply: Reply<Vec<u8>>,
    },
    /// Recreates a session from a decoded snapshot, under its own id.
    Restore {
        state: Box<SessionState>,
        reservation: Reservation,
        reply: Reply<()>,
    },
}

impl Job {
    /// The sessions this job is about (a batch's others are in `Worker::in_batch`).
    pub fn sessions(&self) -> Vec<String> {
        match self {
            Job::Open { record, .. } => vec![record.id.clone()],
            Job::Restore { state, .. } => vec![state.record.id.clone()],
            Job::Step(StepJob { session_id, .. })
            | Job::Close { session_id }
            | Job::Snapshot { session_id, .. } => vec![session_id.clone()],
        }
    }
}

/// One session's timestep, for the worker to run.
pub struct StepJob {
    pub session_id: String,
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

/// What the model and the tracker made of one timestep, and how long each took.
pub struct StepOutcome {
    pub tracks: Vec<TrackView>,
    pub model_ms: f64,
    pub track_ms: f64,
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

    /// Sends the client its answer: the outcome, with this job's timestep and decode time.
    pub fn answer(self, outcome: Result<StepOutcome, ApiError>) {
        let answer = outcome.map(|outcome| FrameAnswer {
            timestep: self.timestep,
            timestamp: self.timestamp,
            cameras_used: self.cameras_used,
            tracks: outcome.tracks,
            timings_ms: Timings {
                decode: self.decode_ms,
                model: outcome.model_ms,
                track: outcome.track_ms,
            },
        });
        let _ = self.reply.send(answer);
    }
}
