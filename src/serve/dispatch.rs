//! The HTTP side's end of the worker's queue: a job in, its answer awaited. A full queue is
//! refused at once (503 with Retry-After), and a job dropped unanswered is the worker's
//! failure (500).
use super::error::ApiError;
use super::queue::JobQueue;
use super::worker::{Job, Reply};
use std::sync::Arc;
use tokio::sync::oneshot;

pub struct Dispatcher {
    queue: Arc<JobQueue<Job>>,
    /// The Retry-After of a 503 for a full queue (`retry_after_s`).
    retry_after_s: u64,
}

impl Dispatcher {
    pub fn new(queue: Arc<JobQueue<Job>>, retry_after_s: u64) -> Self {
        Self {
            queue,
            retry_after_s,
        }
    }

    /// Queues the job `make` builds around its reply channel and waits for the answer.
    pub async fn ask<T>(&self, make: impl FnOnce(Reply<T>) -> Job) -> Result<T, ApiError> {
        let (reply, answer) = oneshot::channel();
        if self.queue.try_push(make(reply)).is_err() {
            return Err(ApiError::queue_full(self.retry_after_s));
        }
        answer.await.map_err(|_| ApiError::worker_failed())?
    }

    /// As `ask`, past the queue's capacity: for small control jobs that must not wait for the
    /// load to pass (a delete).
    pub async fn ask_control<T>(&self, make: impl FnOnce(Reply<T>) -> Job) -> Result<T, ApiError> {
        let (reply, answer) = oneshot::channel();
        self.queue.push_control(make(reply));
        answer.await.map_err(|_| ApiError::worker_failed())?
    }

    /// 503 now when the queue could not take a job, before costly work for one.
    pub fn refuse_if_full(&self) -> Result<(), ApiError> {
        if self.queue.is_full() {
            return Err(ApiError::queue_full(self.retry_after_s));
        }
        Ok(())
    }

    /// The worker lets the session go, after the jobs queued for it (`Job::Close`).
    pub fn close(&self, key: String) {
        self.queue.push_control(Job::Close { key });
    }
}
