//! The bounded queue in front of the model worker. Model jobs beyond the capacity are refused
//! at once (the caller answers 503), so memory never grows with load; control jobs (closing
//! a session) always get in, as there is at most one per session.
use super::metrics::Metrics;
use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

pub struct JobQueue<J> {
    state: Mutex<State<J>>,
    available: Condvar,
    capacity: usize,
    metrics: Arc<Metrics>,
}

struct State<J> {
    jobs: VecDeque<J>,
    closed: bool,
}

impl<J> JobQueue<J> {
    pub fn new(capacity: usize, metrics: Arc<Metrics>) -> Self {
        Self {
            state: Mutex::new(State {
                jobs: VecDeque::with_capacity(capacity),
                closed: false,
            }),
            available: Condvar::new(),
            capacity,
            metrics,
        }
    }

    fn lock(&self) -> MutexGuard<'_, State<J>> {
        self.state
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// A hint for skipping work whose job could not get in; `try_push` decides.
    pub fn is_full(&self) -> bool {
        let state = self.lock();
        state.closed || state.jobs.len() >= self.capacity
    }

    /// Hands the job back when the queue is full or closed.
    pub fn try_push(&self, job: J) -> Result<(), J> {
        let mut state = self.lock();
        if state.closed || state.jobs.len() >= self.capacity {
            return Err(job);
        }
        self.push_locked(&mut state, job);
        Ok(())
    }

    /// Past the capacity: for small control jobs only.
    pub fn push_control(&self, job: J) {
        let mut state = self.lock();
        if !state.closed {
            self.push_locked(&mut state, job);
        }
    }

    fn push_locked(&self, state: &mut State<J>, job: J) {
        state.jobs.push_back(job);
        self.metrics.queue_depth.set(state.jobs.len() as i64);
        self.available.notify_one();
    }

    /// The next job; `None` once the queue is closed and drained.
    pub fn pop(&self) -> Option<J> {
        let mut state = self.lock();
        loop {
            if let Some(job) = state.jobs.pop_front() {
                self.metrics.queue_depth.set(state.jobs.len() as i64);
                return Some(job);
            }
            if state.closed {
                return None;
            }
            state = self
                .available
                .wait(state)
                .unwrap_or_else(|poisoned| poisoned.into_inner());
        }
    }

    /// Up to `max` more jobs for a batch, in queue order, as long as each one at the front
    /// `fits`; waits for them at most `delay` (Triton's `max_queue_delay`). Stops at the first
    /// job that does not fit, which stays first, so nothing is reordered.
    pub fn pop_batch(
        &self,
        max: usize,
        delay: Duration,
        mut fits: impl FnMut(&J) -> bool,
    ) -> Vec<J> {
        let deadline = Instant::now() + delay;
        let mut batch = Vec::new();
        let mut state = self.lock();
        while batch.len() < max {
            match state.jobs.front() {
                Some(job) if fits(job) => {
                    batch.extend(state.jobs.pop_front());
                    self.metrics.queue_depth.set(state.jobs.len() as i64);
                }
                Some(_) => break,
                None => {
                    let now = Instant::now();
                    if state.closed || now >= deadline {
                        break;
                    }
                    state = self
                        .available
                        .wait_timeout(state, deadline - now)
                        .unwrap_or_else(|poisoned| poisoned.into_inner())
                        .0;
                }
            }
        }
        batch
    }

    /// No new jobs; the worker finishes those queued, then stops.
    pub fn close(&self) {
        self.lock().closed = true;
        self.available.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_beyond_capacity_but_takes_control_jobs_and_drains_after_close() {
        let queue = JobQueue::new(1, Arc::new(Metrics::new()));
        assert!(!queue.is_full());
        assert!(queue.try_push(1).is_ok());
        assert!(queue.is_full());
        assert_eq!(queue.try_push(2), Err(2));
        queue.push_control(3);
        queue.close();
        assert_eq!(queue.try_push(4), Err(4));
        assert_eq!(queue.pop(), Some(1));
        assert_eq!(queue.pop(), Some(3));
        assert_eq!(queue.pop(), None);
    }

    #[test]
    fn a_batch_takes_fitting_jobs_in_order_and_stops_at_the_first_misfit() {
        let queue = JobQueue::new(8, Arc::new(Metrics::new()));
        for job in [2, 4, 5, 6] {
            queue.push_control(job);
        }
        let even = |j: &i32| j % 2 == 0;
        assert_eq!(queue.pop_batch(8, Duration::ZERO, even), vec![2, 4]);
        assert_eq!(queue.pop(), Some(5));
        assert_eq!(
            queue.pop_batch(0, Duration::from_secs(5), even),
            Vec::<i32>::new()
        );
        assert_eq!(queue.pop_batch(1, Duration::ZERO, even), vec![6]);
        // An empty queue is waited on for the delay only.
        let start = Instant::now();
        assert!(queue
            .pop_batch(4, Duration::from_millis(20), even)
            .is_empty());
        assert!(start.elapsed() >= Duration::from_millis(20));
    }
}
