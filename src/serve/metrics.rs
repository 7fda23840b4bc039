//! The service's Prometheus metrics, on a registry of its own (served at `GET /metrics`).
use prometheus::process_collector::ProcessCollector;
use prometheus::{
    Encoder, Histogram, HistogramOpts, HistogramVec, IntCounter, IntCounterVec, IntGauge,
    IntGaugeVec, Opts, Registry, TextEncoder,
};

/// Seconds; from a fast metadata read to a slow CPU model step.
const LATENCY_BUCKETS: [f64; 14] = [
    0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0,
];

pub struct Metrics {
    registry: Registry,
    /// The process's own (resident memory, CPU seconds, open file descriptors), under their
    /// standard unprefixed names, so dashboards made for any process read them.
    process: Registry,
    /// By matched route, method and status.
    pub request_seconds: HistogramVec,
    pub model_step_seconds: Histogram,
    /// Timesteps (of different sessions) per model forward: dynamic batching at work.
    pub batch_size: Histogram,
    /// Timesteps answered with tracks.
    pub timesteps: IntCounter,
    /// Of those, the timesteps that lacked at least one of their session's cameras.
    pub missing_camera_frames: IntCounter,
    /// Sessions this replica loaded from `state_store` (its copy was missing or stale).
    pub store_loads: IntCounter,
    /// Always 1, labelled with the version that is running.
    pub build_info: IntGaugeVec,
    pub decode_seconds: Histogram,
    pub queue_depth: IntGauge,
    pub active_sessions: IntGauge,
    /// Reported (active or predicted, not inactive) tracks over all sessions.
    pub active_tracks: IntGauge,
    /// By the error code of the answer, plus `client_gone` for jobs skipped unanswered.
    pub rejected_requests: IntCounterVec,
}

impl Metrics {
    #[expect(
        clippy::expect_used,
        reason = "built once at start-up from constant, valid options (every test builds it)"
    )]
    pub fn new() -> Self {
        let registry = Registry::new_custom(Some("mcmot".into()), None).expect("a valid prefix");
        let histogram = |name: &str, help: &str| {
            Histogram::with_opts(HistogramOpts::new(name, help).buckets(LATENCY_BUCKETS.to_vec()))
                .expect("valid histogram options")
        };
        let gauge =
            |name: &str, help: &str| IntGauge::new(name, help).expect("valid gauge options");
        let metrics = Self {
            request_seconds: HistogramVec::new(
                HistogramOpts::new("http_request_duration_seconds", "HTTP request latency")
                    .buckets(LATENCY_BUCKETS.to_vec()),
                &["route", "method", "status"],
            )
            .expect("valid histogram options"),
            model_step_seconds: histogram(
                "model_step_duration_seconds",
                "One model forward pass plus the tracker update, on the worker",
            ),
            batch_size: Histogram::with_opts(
                HistogramOpts::new(
                    "batch_size",
                    "Timesteps of different sessions run as one model forward",
                )
                .buckets(vec![1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 32.0]),
            )
            .expect("valid histogram options"),
            timesteps: IntCounter::new("timesteps_total", "Timesteps answered with tracks")
                .expect("valid counter options"),
            missing_camera_frames: IntCounter::new(
                "missing_camera_frames_total",
                "Timesteps answered without an image from at least one of the session's cameras",
            )
            .expect("valid counter options"),
            store_loads: IntCounter::new(
                "state_store_loads_total",
                "Sessions loaded from the state store because this replica's copy was missing \
                 or stale",
            )
            .expect("valid counter options"),
            build_info: IntGaugeVec::new(
                Opts::new("build_info", "The running build (always 1)"),
                &["version"],
            )
            .expect("valid gauge options"),
            decode_seconds: histogram(
                "decode_duration_seconds",
                "Decoding and resizing one timestep's images",
            ),
            queue_depth: gauge("queue_depth", "Model jobs waiting for the worker"),
            active_sessions: gauge("active_sessions", "Open sessions"),
            active_tracks: gauge(
                "active_tracks",
                "Reported (active or predicted) tracks over all sessions",
            ),
            rejected_requests: IntCounterVec::new(
                Opts::new(
                    "rejected_requests_total",
                    "Requests answered with an error, by reason",
                ),
                &["reason"],
            )
            .expect("valid counter options"),
            registry,
            process: Registry::new(),
        };
        metrics.register();
        metrics
            .build_info
            .with_label_values(&[env!("CARGO_PKG_VERSION")])
            .set(1);
        metrics
    }

    /// Puts every metric on the service's registry, the process collector on its own.
    #[expect(
        clippy::expect_used,
        reason = "once, at start-up, with unique names (every test registers them)"
    )]
    fn register(&self) {
        self.process
            .register(Box::new(ProcessCollector::for_self()))
            .expect("the process collector registers once");
        for collector in [
            Box::new(self.request_seconds.clone()) as Box<dyn prometheus::core::Collector>,
            Box::new(self.model_step_seconds.clone()),
            Box::new(self.batch_size.clone()),
            Box::new(self.timesteps.clone()),
            Box::new(self.missing_camera_frames.clone()),
            Box::new(self.store_loads.clone()),
            Box::new(self.build_info.clone()),
            Box::new(self.decode_seconds.clone()),
            Box::new(self.queue_depth.clone()),
            Box::new(self.active_sessions.clone()),
            Box::new(self.active_tracks.clone()),
            Box::new(self.rejected_requests.clone()),
        ] {
            self.registry
                .register(collector)
                .expect("metric names are unique");
        }
    }

    /// The text exposition format.
    pub fn render(&self) -> String {
        let mut buffer = Vec::new();
        let encoded = TextEncoder::new()
            .encode(&self.registry.gather(), &mut buffer)
            .and_then(|()| TextEncoder::new().encode(&self.process.gather(), &mut buffer));
        if let Err(error) = encoded {
            tracing::error!(%error, "cannot encode the metrics");
        }
        String::from_utf8_lossy(&buffer).into_owned()
    }
}

impl Default for Metrics {
    fn default() -> Self {
        Self::new()
    }
}
