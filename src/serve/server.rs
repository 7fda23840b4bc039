//! Start-up and shutdown: load the scenes and the model, listen, expire idle sessions, and on
//! SIGINT/SIGTERM stop accepting, answer what is in flight, drain the worker and exit.
use super::app::{router, Shared};
use super::config::ServeConfig;
use super::metrics::Metrics;
use super::queue::JobQueue;
use super::scenes::SceneCatalog;
use super::session::Sessions;
use super::worker::{self, Batching, Job, WorkerSettings};
use anyhow::{Context, Result};
use std::io::Write;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Printed on stdout once the socket is bound, so callers that asked for port 0 learn the port.
pub const LISTENING_PREFIX: &str = "mcmot serve listening on http://";

pub fn run(config: ServeConfig, torch_threads: i32) -> Result<()> {
    let checkpoint = config
        .model
        .clone()
        .context("no model to serve: pass --model or set `model` in the serve config")?;
    let catalog = SceneCatalog::load(&config.scenes_dir)?;
    let metrics = Arc::new(Metrics::new());
    let idle_timeout = Duration::from_secs(config.session_idle_timeout_s);
    let sessions = Arc::new(Sessions::new(
        config.max_sessions,
        idle_timeout,
        Arc::clone(&metrics),
    ));
    let queue = Arc::new(JobQueue::new(config.queue_capacity, Arc::clone(&metrics)));
    let device = config
        .device
        .resolve()
        .context("serve config field `device`")?;
    let compute_kind = config
        .precision
        .resolve(device)
        .context("serve config field `precision`")?;
    let tracker_overrides = config.clone();
    let worker = worker::spawn(
        WorkerSettings {
            checkpoint,
            tracker_kind: config.tracker_kind,
            tracker: Box::new(move |base| tracker_overrides.tracker(base)),
            torch_threads,
            device,
            compute_kind,
            batching: Batching {
                max_batch: config.max_batch,
                max_delay: Duration::from_millis(config.max_batch_delay_ms),
            },
        },
        Arc::clone(&queue),
        Arc::clone(&sessions),
        Arc::clone(&metrics),
    )?;
    let state = Arc::new(Shared {
        config: config.clone(),
        catalog,
        sessions: Arc::clone(&sessions),
        queue: Arc::clone(&queue),
        worker: worker.status.clone(),
        metrics,
    });
    let worker_queue = Arc::clone(&queue);
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    let served = runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(config.listen)
            .await
            .with_context(|| format!("cannot listen on {}", config.listen))?;
        let address = listener.local_addr()?;
        println!("{LISTENING_PREFIX}{address}");
        std::io::stdout().flush()?;
        tracing::info!(%address, scenes = ?state.catalog.names(), "serving");
        let expiry = tokio::spawn(expire_idle_sessions(
            Arc::clone(&sessions),
            Arc::clone(&queue),
            idle_timeout,
        ));
        let result = axum::serve(listener, router(state))
            .with_graceful_shutdown(shutdown_signal())
            .await
            .context("the HTTP server failed");
        expiry.abort();
        result
    });
    // In-flight requests have their answers; let the worker finish what is queued.
    worker_queue.close();
    worker.join();
    tracing::info!("stopped");
    served
}

async fn expire_idle_sessions(
    sessions: Arc<Sessions>,
    queue: Arc<JobQueue<Job>>,
    idle_timeout: Duration,
) {
    let period = (idle_timeout / 4).clamp(Duration::from_millis(100), Duration::from_secs(10));
    let mut ticks = tokio::time::interval(period);
    loop {
        ticks.tick().await;
        for session_id in sessions.expire_idle(Instant::now()) {
            tracing::info!(%session_id, "session expired after being idle");
            queue.push_control(Job::Close { session_id });
        }
    }
}

async fn shutdown_signal() {
    let interrupt = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut signal) => {
                signal.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    tokio::select! {
        _ = interrupt => tracing::info!("SIGINT: finishing in-flight requests"),
        _ = terminate => tracing::info!("SIGTERM: finishing in-flight requests"),
    }
}
