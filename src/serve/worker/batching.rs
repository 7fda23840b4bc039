//! Dynamic batching: up to `max_batch` queued timesteps of different sessions run as one
//! forward, waiting at most `max_delay` for them; a lone session never waits.
use super::jobs::{Job, StepJob};
use crate::serve::queue::JobQueue;
use std::time::Duration;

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

    /// `first` and the timesteps queued right behind it, one per session, in queue order.
    /// The batch never outgrows the `open_sessions`, so a lone session never waits.
    pub fn gather(
        &self,
        first: StepJob,
        queue: &JobQueue<Job>,
        open_sessions: usize,
    ) -> Vec<StepJob> {
        let max_more = self.max_batch.min(open_sessions).saturating_sub(1);
        let mut in_batch = vec![first.key.clone()];
        let more = queue.pop_batch(max_more, self.max_delay, |job| match job {
            Job::Step(step) if !in_batch.contains(&step.key) => {
                in_batch.push(step.key.clone());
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
}
