//! The one thread that owns the model and every session's model state (scene cache, track
//! queries). tch tensors are Send but not Sync, so all model work happens here, one job at a
//! time, in queue order; that order is also what makes each session's timesteps sequential.
//! With a `state_dir` or a `state_store`, each answered timestep's session state is saved
//! here too, before its answer is sent (src/serve/persist). Nothing here knows HTTP: jobs come in on the queue,
//! answers leave on each job's reply channel.
mod batching;
mod jobs;
mod model_sessions;
mod persistence;
mod runner;
mod spawn;
#[cfg(test)]
mod tests;

pub use batching::Batching;
pub use jobs::{Job, Reply, StepJob};
pub use persistence::Durability;
pub use spawn::{spawn, WorkerHandle, WorkerSettings, WorkerStatus};
