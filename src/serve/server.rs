//! Start-up and shutdown: load the scenes and the model, listen, expire idle sessions, and on
//! SIGINT/SIGTERM stop accepting, answer what is in flight, drain the worker and exit.
use super::app::{router, AppState};
use super::auth::Authenticator;
use super::config::ServeConfig;
use super::decode_pool::DecodePool;
use super::dispatch::Dispatcher;
use super::event_streams::EventStreams;
use super::handlers::ops::Draining;
use super::listener::{self, ConnectionLimits};
use super::metrics::Metrics;
use super::persist::session_store::SessionStore;
use super::persist::state_dir::StateDir;
use super::queue::JobQueue;
use super::saved_sessions::restore_saved_sessions;
use super::scenes::SceneCatalog;
use super::session_key::public_id;
use super::session_registry::Sessions;
use super::store_sync::StoreSync;
use super::worker::{self, Batching, Durability, Job, WorkerHandle, WorkerSettings};
use anyhow::{Context, Result};
use std::io::Write;
use std::path::PathBuf;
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
    if config.snapshot_key.is_none() {
        tracing::warn!(
            "no `snapshot_key`: session snapshots are checksummed, not authenticated, so \
             anyone holding one can edit it before it is restored"
        );
    }
    let metrics = Arc::new(Metrics::new());
    let sessions = Arc::new(Sessions::new(
        config.max_sessions,
        Duration::from_secs(config.session_idle_timeout_s),
        Arc::clone(&metrics),
    ));
    let queue = Arc::new(JobQueue::new(config.queue_capacity, Arc::clone(&metrics)));
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    let store = connect_store(&config, &runtime)?;
    let durability = match (&store, &config.state_dir) {
        (Some(store), _) => Durability::Store {
            store: store.clone(),
            runtime: runtime.handle().clone(),
        },
        (None, Some(dir)) => Durability::Dir(StateDir::open(dir)?),
        (None, None) => Durability::Memory,
    };
    let worker = start_worker(
        &config,
        checkpoint,
        torch_threads,
        durability,
        &queue,
        &sessions,
        &metrics,
    )?;
    let dispatcher = Arc::new(Dispatcher::new(Arc::clone(&queue), config.retry_after_s));
    let store_sync = Arc::new(StoreSync::new(
        store,
        Arc::clone(&sessions),
        Arc::clone(&dispatcher),
        worker.status.snapshot_seal.clone(),
        Arc::clone(&metrics),
    ));
    let state = AppState {
        config: Arc::new(config.clone()),
        catalog: Arc::new(catalog),
        sessions: Arc::clone(&sessions),
        worker: dispatcher,
        store_sync,
        worker_status: Arc::new(worker.status.clone()),
        decoders: Arc::new(DecodePool::new(
            &config,
            worker.status.model_image_size,
            Arc::clone(&metrics),
        )),
        metrics,
        draining: Draining::default(),
        auth: Arc::new(Authenticator::new(
            &config.auth_tokens,
            config.snapshot_key.as_ref(),
        )),
        event_streams: Arc::new(EventStreams::new(
            config.max_event_streams_per_session,
            config.event_stream_cap(),
        )),
    };
    let served = runtime.block_on(serve(config, state, Arc::clone(&queue)));
    // In-flight requests have their answers; let the worker finish what is queued.
    queue.close();
    worker.join();
    tracing::info!("stopped");
    served
}

/// The session store of `state_store`, if one is set, connected.
fn connect_store(
    config: &ServeConfig,
    runtime: &tokio::runtime::Runtime,
) -> Result<Option<SessionStore>> {
    let Some(url) = &config.state_store else {
        return Ok(None);
    };
    let store = runtime.block_on(SessionStore::connect(
        url,
        Duration::from_millis(config.state_store_timeout_ms),
        Duration::from_secs(config.session_idle_timeout_s),
    ))?;
    tracing::info!("sessions are kept in the shared `state_store`");
    Ok(Some(store))
}

/// The model worker, loaded, with the sessions of `state_dir` (if any) reopened on it.
fn start_worker(
    config: &ServeConfig,
    checkpoint: PathBuf,
    torch_threads: i32,
    durability: Durability,
    queue: &Arc<JobQueue<Job>>,
    sessions: &Arc<Sessions>,
    metrics: &Arc<Metrics>,
) -> Result<WorkerHandle> {
    let device = config
        .device
        .resolve()
        .context("serve config field `device`")?;
    let compute_kind = config
        .precision
        .resolve(device)
        .context("serve config field `precision`")?;
    let tracker_overrides = config.clone();
    let state_dir = match &durability {
        Durability::Dir(dir) => Some(dir.clone()),
        _ => None,
    };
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
            max_bev_cells: config.max_bev_cells,
            durability,
            snapshot_key: config.snapshot_key.clone(),
        },
        Arc::clone(queue),
        Arc::clone(sessions),
        Arc::clone(metrics),
    )?;
    if let Some(dir) = &state_dir {
        restore_saved_sessions(dir, &worker.status.snapshot_seal, queue, sessions)?;
    }
    Ok(worker)
}

/// Listens and answers until a shutdown signal, then until the requests in flight are
/// answered or `shutdown_timeout_s` has passed (an error).
async fn serve(config: ServeConfig, state: AppState, queue: Arc<JobQueue<Job>>) -> Result<()> {
    let listener = tokio::net::TcpListener::bind(config.listen)
        .await
        .with_context(|| format!("cannot listen on {}", config.listen))?;
    let address = listener.local_addr()?;
    println!("{LISTENING_PREFIX}{address}");
    std::io::stdout().flush()?;
    tracing::info!(%address, scenes = ?state.catalog.names(), "serving");
    let sessions = Arc::clone(&state.sessions);
    let expiry = tokio::spawn(expire_idle_sessions(
        Arc::clone(&sessions),
        queue,
        Duration::from_secs(config.session_idle_timeout_s),
    ));
    let signalled = Arc::new(tokio::sync::Notify::new());
    let connection_limits = ConnectionLimits {
        header_read_timeout: Duration::from_secs(config.header_read_timeout_s),
        keep_alive_timeout: Duration::from_secs(config.keep_alive_timeout_s),
        max_connections: config.max_connections,
    };
    let server = listener::serve(
        listener,
        router(state.clone()),
        connection_limits,
        shutdown_signal(state.draining.clone(), Arc::clone(&signalled)),
    );
    let shutdown_deadline = Duration::from_secs(config.shutdown_timeout_s);
    let deadline = async {
        signalled.notified().await;
        // Event streams never finish by themselves; they must not hold the drain up.
        sessions.end_viewing();
        tokio::time::sleep(shutdown_deadline).await;
    };
    let result = tokio::select! {
        () = server => Ok(()),
        _ = deadline => Err(anyhow::anyhow!(
            "requests still in flight {}s after the shutdown signal \
             (`shutdown_timeout_s`): exiting without them",
            shutdown_deadline.as_secs()
        )),
    };
    expiry.abort();
    result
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
        for key in sessions.expire_idle(Instant::now()) {
            tracing::info!(session_id = %public_id(&key), "session expired after being idle");
            queue.push_control(Job::Close { key });
        }
    }
}

/// Resolves on SIGINT or SIGTERM, after marking the server draining.
async fn shutdown_signal(draining: Draining, signalled: Arc<tokio::sync::Notify>) {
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
    draining.start();
    signalled.notify_one();
}
