//! `configs/serve.toml`: where to listen, which model and scenes to serve, and the limits that
//! keep the service bounded. Every key can be overridden by an `MCMOT_SERVE_<KEY>` variable.
use super::auth::AuthTokens;
use super::persist::seal::SnapshotKey;
use crate::model::{DeviceSpec, Precision};
use crate::track::{TrackerConfig, TrackerKind};
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

pub const ENV_PREFIX: &str = "MCMOT_SERVE_";

/// What to do with an image whose size differs from its camera's calibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ImageSizePolicy {
    /// Reject it (422): a wrong size usually means a wrong camera or a wrong calibration.
    Exact,
    /// Resize it to the model's input like any other image; boxes stay in calibration pixels.
    Resize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServeConfig {
    pub listen: SocketAddr,
    /// The checkpoint to serve; `--model` overrides it.
    pub model: Option<PathBuf>,
    /// Scene configs (`*.toml`) that sessions may name; relative to the working directory.
    pub scenes_dir: PathBuf,
    /// Model jobs waiting for the worker; beyond this, requests get 503 with Retry-After.
    pub queue_capacity: usize,
    /// Open sessions at once; beyond this, new sessions get 429.
    pub max_sessions: usize,
    /// A session untouched this long is closed.
    pub session_idle_timeout_s: u64,
    /// Largest request body accepted (413 beyond it).
    pub max_body_bytes: usize,
    pub image_size_policy: ImageSizePolicy,
    /// The Retry-After a client gets with a 503 for a full queue.
    pub retry_after_s: u64,
    /// The association; by default the one the checkpoint's thresholds were tuned for.
    pub tracker_kind: Option<TrackerKind>,
    /// Thresholds over the checkpoint's own (or docs/design.md §9's defaults).
    pub det_thresh: Option<f64>,
    pub track_thresh: Option<f64>,
    pub reid_thresh: Option<f64>,
    /// Where the model runs: `auto`, `cpu`, `cuda` or `cuda:N`.
    pub device: DeviceSpec,
    /// `auto` (bf16 where the hardware has it), `fp32` or `bf16`.
    pub precision: Precision,
    /// Timesteps of different sessions run as one model forward (1: no batching).
    pub max_batch: usize,
    /// How long the worker waits for more sessions' timesteps to fill a batch.
    pub max_batch_delay_ms: u64,
    /// A session's ground area: its longer side at most this (metres) ...
    pub max_area_m: f64,
    /// ... and at most this many cells of the model's BEV grid (memory and time grow with it).
    pub max_bev_cells: i64,
    /// Cameras in one session.
    pub max_cameras: usize,
    /// Pixels of one camera image (its calibration, and each image's header).
    pub max_image_pixels: u64,
    /// Pixels of one timestep's images together, checked from their headers before decoding.
    pub max_request_pixels: u64,
    /// Requests decoding images at once; beyond this, 503 with Retry-After.
    pub max_concurrent_decodes: usize,
    /// After SIGINT/SIGTERM, how long requests in flight may take before the server exits
    /// without them (non-zero status).
    pub shutdown_timeout_s: u64,
    /// Where every session's state is saved after each answered timestep, and restored from
    /// on start (unset: sessions live in memory only). Created if missing.
    pub state_dir: Option<PathBuf>,
    /// A Redis URL (`redis://host:port/`) where every session's state is saved after each
    /// answered timestep, shared by all replicas: any of them answers any session, and one
    /// that is lost loses nothing. Not with `state_dir`.
    pub state_store: Option<String>,
    /// A call to `state_store` that has not answered by then fails (503, the request changes
    /// nothing).
    pub state_store_timeout_ms: u64,
    /// A request's headers must arrive within this, counted from when its connection is ready
    /// for it (also while a kept-alive connection waits for its next request).
    pub header_read_timeout_s: u64,
    /// A request's body must have arrived this long after its headers: 408 and the connection
    /// closes otherwise.
    pub body_read_timeout_s: u64,
    /// A connection with no request in flight and no bytes moving for this long is closed.
    pub keep_alive_timeout_s: u64,
    /// Open connections at once; beyond this, new ones wait in the listen backlog unaccepted.
    pub max_connections: usize,
    /// Bearer tokens; when any is set, every `/v1/...` route needs one (401 otherwise) and a
    /// session belongs to the token that opened it. Env: comma-separated.
    pub auth_tokens: AuthTokens,
    /// Whether sessions may ask (`viewer_frames` at creation) for downscaled camera frames in
    /// their `/v1/sessions/{id}/events`, which `/viewer` shows. Off: viewers get tracks only.
    pub viewer_frames: bool,
    /// Signs snapshots (HMAC-SHA256) and keys session owners' token digests; replicas that
    /// trade sessions share it. Unset: snapshots are only checksummed, so anyone can edit one.
    pub snapshot_key: Option<SnapshotKey>,
    /// Event streams (`GET /v1/sessions/{id}/events`) open at once on one session ...
    pub max_event_streams_per_session: usize,
    /// ... and on the whole server (at most `max_connections` − 1: each holds a connection).
    pub max_event_streams: usize,
}

const AUTH_TOKENS_KEY: &str = "auth_tokens";
/// A secret is a string however it looks: `MCMOT_SERVE_SNAPSHOT_KEY=1234...` is not a number.
const SNAPSHOT_KEY_KEY: &str = "snapshot_key";
/// Every connection holds a file descriptor; far beyond this the process runs out of them.
pub const MAX_CONNECTIONS_LIMIT: usize = 65_536;
/// Batches beyond this gain nothing on a CPU and hold every session in them back.
pub const MAX_BATCH_LIMIT: usize = 64;
/// A longer wait would cost more latency than any batch could save.
pub const MAX_BATCH_DELAY_LIMIT_MS: u64 = 1000;

impl Default for ServeConfig {
    fn default() -> Self {
        Self {
            listen: SocketAddr::from(([127, 0, 0, 1], 8080)),
            model: None,
            scenes_dir: PathBuf::from("configs/scenes"),
            queue_capacity: 8,
            max_sessions: 64,
            session_idle_timeout_s: 600,
            max_body_bytes: 64 * 1024 * 1024,
            image_size_policy: ImageSizePolicy::Exact,
            retry_after_s: 1,
            tracker_kind: None,
            det_thresh: None,
            track_thresh: None,
            reid_thresh: None,
            device: DeviceSpec::Auto,
            precision: Precision::Auto,
            max_batch: 1,
            max_batch_delay_ms: 2,
            max_area_m: 200.0,
            max_bev_cells: 40_000,
            max_cameras: 16,
            max_image_pixels: 4096 * 4096,
            max_request_pixels: 8 * 1920 * 1080,
            max_concurrent_decodes: 2,
            shutdown_timeout_s: 30,
            state_dir: None,
            state_store: None,
            state_store_timeout_ms: 2000,
            header_read_timeout_s: 30,
            body_read_timeout_s: 60,
            keep_alive_timeout_s: 15,
            max_connections: 128,
            auth_tokens: AuthTokens::default(),
            viewer_frames: false,
            snapshot_key: None,
            max_event_streams_per_session: 8,
            max_event_streams: 32,
        }
    }
}

impl ServeConfig {
    /// The file (absent: defaults), then the `MCMOT_SERVE_*` variables of `env` over it.
    pub fn load(
        file: Option<&Path>,
        env: impl IntoIterator<Item = (String, String)>,
    ) -> Result<Self> {
        let mut table = match file {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read serve config {}", path.display()))?;
                toml::from_str::<toml::Table>(&text)
                    .with_context(|| format!("serve config {} is not valid TOML", path.display()))?
            }
            None => toml::Table::new(),
        };
        let known = Self::keys();
        for (name, raw) in env {
            let Some(key) = name.strip_prefix(ENV_PREFIX) else {
                continue;
            };
            let key = key.to_lowercase();
            // The environment is shared (Kubernetes injects `<SERVICE>_SERVICE_HOST` for every
            // Service): a variable that is no config key is not ours, so it is skipped, not
            // fatal. A misspelt key in the file still is.
            if !known.contains(&key) {
                tracing::warn!(
                    variable = %name,
                    "ignoring an MCMOT_SERVE_* variable that is not a serve config key"
                );
                continue;
            }
            let value = if key == AUTH_TOKENS_KEY {
                comma_separated(&raw)
            } else if key == SNAPSHOT_KEY_KEY {
                toml::Value::String(raw)
            } else {
                env_value(&raw)
            };
            table.insert(key, value);
        }
        let config: ServeConfig = table
            .try_into()
            .context("invalid serve config (file keys or MCMOT_SERVE_* variables)")?;
        config.validate()?;
        Ok(config)
    }

    /// Every config key, as the file and the `MCMOT_SERVE_*` variables name them.
    pub fn keys() -> Vec<String> {
        match serde_json::to_value(ServeConfig::default()) {
            Ok(serde_json::Value::Object(fields)) => fields.keys().cloned().collect(),
            _ => unreachable!("a struct serializes to a JSON object"),
        }
    }

    pub fn validate(&self) -> Result<()> {
        for (field, value) in [
            ("queue_capacity", self.queue_capacity),
            ("max_sessions", self.max_sessions),
            ("max_body_bytes", self.max_body_bytes),
            ("max_cameras", self.max_cameras),
            ("max_concurrent_decodes", self.max_concurrent_decodes),
            ("max_connections", self.max_connections),
            (
                "max_event_streams_per_session",
                self.max_event_streams_per_session,
            ),
            ("max_event_streams", self.max_event_streams),
            ("max_bev_cells", self.max_bev_cells.max(0) as usize),
            ("max_image_pixels", self.max_image_pixels as usize),
            ("max_request_pixels", self.max_request_pixels as usize),
        ] {
            if value == 0 {
                bail!("serve config field `{field}`: must be at least 1");
            }
        }
        if !(1..=MAX_BATCH_LIMIT).contains(&self.max_batch) {
            bail!(
                "serve config field `max_batch`: must be 1 to {MAX_BATCH_LIMIT}, got {}",
                self.max_batch
            );
        }
        if self.max_batch_delay_ms > MAX_BATCH_DELAY_LIMIT_MS {
            bail!(
                "serve config field `max_batch_delay_ms`: must be at most \
                 {MAX_BATCH_DELAY_LIMIT_MS}, got {}",
                self.max_batch_delay_ms
            );
        }
        if !(self.max_area_m.is_finite() && self.max_area_m > 0.0) {
            bail!(
                "serve config field `max_area_m`: must be a positive number of metres, got {}",
                self.max_area_m
            );
        }
        if !(1..=3600).contains(&self.shutdown_timeout_s) {
            bail!(
                "serve config field `shutdown_timeout_s`: must be 1 to 3600 seconds, got {}",
                self.shutdown_timeout_s
            );
        }
        for (field, seconds) in [
            ("header_read_timeout_s", self.header_read_timeout_s),
            ("body_read_timeout_s", self.body_read_timeout_s),
            ("keep_alive_timeout_s", self.keep_alive_timeout_s),
        ] {
            if !(1..=86_400).contains(&seconds) {
                bail!("serve config field `{field}`: must be 1 to 86400 seconds, got {seconds}");
            }
        }
        if self.max_connections > MAX_CONNECTIONS_LIMIT {
            bail!(
                "serve config field `max_connections`: must be at most {MAX_CONNECTIONS_LIMIT}, \
                 got {}",
                self.max_connections
            );
        }
        self.validate_replication()?;
        self.auth_tokens
            .validate()
            .with_context(|| format!("serve config field `{AUTH_TOKENS_KEY}`"))?;
        if self.session_idle_timeout_s == 0 {
            bail!("serve config field `session_idle_timeout_s`: must be at least 1 second");
        }
        self.tracker(TrackerConfig::default_for(
            self.tracker_kind.unwrap_or_default(),
        ))
        .map(|_| ())
    }

    /// The stream caps (streams hold connections: some must be left for everyone else) and
    /// the snapshot key.
    /// What replicas need to agree on and stay answerable: event streams, the snapshot key,
    /// where sessions are kept.
    fn validate_replication(&self) -> Result<()> {
        if self.state_dir.is_some() && self.state_store.is_some() {
            bail!(
                "serve config fields `state_dir` and `state_store`: set one (a node's own \
                 directory, or the store all replicas share), not both"
            );
        }
        if !(1..=60_000).contains(&self.state_store_timeout_ms) {
            bail!(
                "serve config field `state_store_timeout_ms`: must be 1 to 60000 ms, got {}",
                self.state_store_timeout_ms
            );
        }

        if let Some(key) = &self.snapshot_key {
            key.validate()
                .with_context(|| format!("serve config field `{SNAPSHOT_KEY_KEY}`"))?;
        }
        Ok(())
    }

    /// The tracker thresholds: this config's over `base` (the checkpoint's).
    /// The event streams open at once: `max_event_streams`, and always fewer than
    /// `max_connections`, since each stream holds a connection.
    pub fn event_stream_cap(&self) -> usize {
        self.max_event_streams
            .min(self.max_connections.saturating_sub(1))
    }

    pub fn tracker(&self, base: TrackerConfig) -> Result<TrackerConfig> {
        base.with_overrides(self.det_thresh, self.track_thresh, self.reid_thresh)
            .context("serve config")
    }
}

/// `MCMOT_SERVE_AUTH_TOKENS=a,b`: tokens hold no commas, and a list needs no TOML quoting;
/// an empty value is no tokens (auth off).
fn comma_separated(raw: &str) -> toml::Value {
    if raw.trim().is_empty() {
        return toml::Value::Array(Vec::new());
    }
    toml::Value::Array(
        raw.split(',')
            .map(|token| toml::Value::String(token.trim().to_owned()))
            .collect(),
    )
}

/// A variable's value as TOML (numbers, booleans) or, failing that, as a plain string
/// (addresses and paths), so `MCMOT_SERVE_LISTEN=127.0.0.1:0` needs no quotes.
fn env_value(raw: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("value = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("value"))
        .unwrap_or_else(|| toml::Value::String(raw.to_owned()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vars(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn env_overrides_numbers_addresses_and_enums() {
        let config = ServeConfig::load(
            None,
            vars(&[
                ("MCMOT_SERVE_QUEUE_CAPACITY", "1"),
                ("MCMOT_SERVE_LISTEN", "127.0.0.1:0"),
                ("MCMOT_SERVE_IMAGE_SIZE_POLICY", "resize"),
                ("MCMOT_SERVE_DET_THRESH", "0.3"),
                ("PATH", "/bin"),
            ]),
        )
        .unwrap();
        assert_eq!(config.queue_capacity, 1);
        assert_eq!(config.listen.port(), 0);
        assert_eq!(config.image_size_policy, ImageSizePolicy::Resize);
        assert_eq!(config.det_thresh, Some(0.3));
    }

    #[test]
    fn unknown_variables_are_skipped_but_unknown_file_keys_and_bad_limits_are_named() {
        let config = ServeConfig::load(
            None,
            vars(&[
                ("MCMOT_SERVE_SERVICE_HOST", "10.0.0.1"),
                ("MCMOT_SERVE_SERVICE_PORT", "80"),
                ("MCMOT_SERVE_QUEUE_CAPACITY", "3"),
            ]),
        )
        .unwrap();
        assert_eq!(config.queue_capacity, 3);
        assert!(ServeConfig::keys().contains(&"tracker_kind".to_string()));
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("serve.toml");
        std::fs::write(&file, "queue_size = 1\n").unwrap();
        let err = ServeConfig::load(Some(&file), Vec::new()).unwrap_err();
        assert!(format!("{err:#}").contains("queue_size"), "{err:#}");
        let err = ServeConfig::load(None, vars(&[("MCMOT_SERVE_MAX_SESSIONS", "0")])).unwrap_err();
        assert!(format!("{err:#}").contains("max_sessions"), "{err:#}");
        for (key, value, field) in [
            ("MCMOT_SERVE_MAX_BATCH", "0", "max_batch"),
            ("MCMOT_SERVE_MAX_BATCH", "65", "max_batch"),
            (
                "MCMOT_SERVE_MAX_BATCH_DELAY_MS",
                "1001",
                "max_batch_delay_ms",
            ),
            ("MCMOT_SERVE_PRECISION", "fp16", "fp16"),
            (
                "MCMOT_SERVE_HEADER_READ_TIMEOUT_S",
                "0",
                "header_read_timeout_s",
            ),
            ("MCMOT_SERVE_MAX_CONNECTIONS", "0", "max_connections"),
            ("MCMOT_SERVE_AUTH_TOKENS", "a,,b", "auth_tokens"),
            ("MCMOT_SERVE_DEVICE", "gpu", "gpu"),
            ("MCMOT_SERVE_SNAPSHOT_KEY", "too-short", "snapshot_key"),
            (
                "MCMOT_SERVE_MAX_EVENT_STREAMS_PER_SESSION",
                "0",
                "max_event_streams_per_session",
            ),
            ("MCMOT_SERVE_MAX_EVENT_STREAMS", "0", "max_event_streams"),
        ] {
            let err = ServeConfig::load(None, vars(&[(key, value)])).unwrap_err();
            assert!(format!("{err:#}").contains(field), "{key}={value}: {err:#}");
        }
        let config = ServeConfig::load(
            None,
            vars(&[
                ("MCMOT_SERVE_DEVICE", "cuda:1"),
                ("MCMOT_SERVE_PRECISION", "fp32"),
                ("MCMOT_SERVE_MAX_BATCH", "4"),
            ]),
        )
        .unwrap();
        assert_eq!(config.device, DeviceSpec::Cuda(1));
        // A small `max_connections` lowers the streams' cap rather than stopping the server.
        let few = ServeConfig::load(None, vars(&[("MCMOT_SERVE_MAX_CONNECTIONS", "4")])).unwrap();
        assert_eq!((few.event_stream_cap(), config.event_stream_cap()), (3, 32));
        let tokens = ServeConfig::load(None, vars(&[("MCMOT_SERVE_AUTH_TOKENS", "a1, b2")]))
            .unwrap()
            .auth_tokens;
        assert_eq!(tokens, AuthTokens(vec!["a1".into(), "b2".into()]));
        let none = ServeConfig::load(None, vars(&[("MCMOT_SERVE_AUTH_TOKENS", "")])).unwrap();
        assert!(none.auth_tokens.0.is_empty());
        assert_eq!(config.precision, Precision::Fp32);
        assert_eq!(config.max_batch, 4);
    }

    #[test]
    fn a_snapshot_key_is_a_string_however_it_looks_and_debug_hides_it() {
        let digits = "12345678901234567890";
        let config =
            ServeConfig::load(None, vars(&[("MCMOT_SERVE_SNAPSHOT_KEY", digits)])).unwrap();
        assert_eq!(config.snapshot_key, Some(SnapshotKey::new(digits)));
        assert!(!format!("{config:?}").contains(digits));
        assert_eq!(ServeConfig::default().snapshot_key, None);
    }

    #[test]
    fn the_bundled_config_loads() {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/serve.toml");
        let config = ServeConfig::load(Some(&file), Vec::new()).unwrap();
        assert_eq!(config.session_idle_timeout_s, 600);
    }
}
