//! `state_store`: every session's snapshot in Redis, shared by all replicas, so that any of
//! them can answer any session and a lost replica loses nothing.
//!
//! One hash per session, `mcmot:session:<key>`, with `version` (the timesteps the state has
//! answered) and `state` (the snapshot bytes, src/serve/persist/snapshot.rs). Every write is a
//! compare-and-set on `version`, so a replica holding a stale copy can never overwrite a newer
//! state; each one renews the key's TTL, the idle timeout. Every call gives up after
//! `state_store_timeout_ms`, so a hung Redis is an error, not a hung request.
use anyhow::{Context, Result};
use redis::aio::{ConnectionManager, ConnectionManagerConfig};
use redis::{AsyncCommands, Script};
use std::time::Duration;

const KEY_PREFIX: &str = "mcmot:session:";

/// Why a call to the store failed: it could not be reached, or did not answer in time.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StoreError(pub String);

impl std::fmt::Display for StoreError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the session store (`state_store`) {}", self.0)
    }
}

/// What a write found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Written {
    Done,
    /// The stored state was not the one the write expected: someone else moved it on (or,
    /// for a new session, it exists already). Nothing was written.
    Conflict,
}

/// A session as stored: its version and snapshot bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StoredSession {
    pub version: u64,
    pub state: Vec<u8>,
}

#[derive(Clone)]
pub struct SessionStore {
    connection: ConnectionManager,
    timeout: Duration,
    ttl: Duration,
}

/// KEYS[1] the session; ARGV: the expected version ("" for none: a new session), the new
/// version, the state, the TTL in ms. 1 when written, 0 on a conflict.
const COMPARE_AND_SET: &str = r"
local stored = redis.call('HGET', KEYS[1], 'version')
if ARGV[1] == '' then
  if stored then return 0 end
elseif stored ~= ARGV[1] then
  return 0
end
redis.call('HSET', KEYS[1], 'version', ARGV[2], 'state', ARGV[3])
redis.call('PEXPIRE', KEYS[1], ARGV[4])
return 1
";

/// KEYS[1] the session; ARGV[1] the TTL in ms. The stored version (renewing the TTL), or nil.
const TOUCH: &str = r"
local stored = redis.call('HGET', KEYS[1], 'version')
if stored then redis.call('PEXPIRE', KEYS[1], ARGV[1]) end
return stored
";

impl SessionStore {
    /// Connects to `url` (`redis://host:port/db`); sessions expire after `ttl` unused.
    pub async fn connect(url: &str, timeout: Duration, ttl: Duration) -> Result<Self> {
        let client = redis::Client::open(url)
            .with_context(|| format!("serve config `state_store`: {url:?} is not a Redis URL"))?;
        let config = ConnectionManagerConfig::new()
            .set_connection_timeout(Some(timeout))
            .set_response_timeout(Some(timeout));
        let connection =
            tokio::time::timeout(timeout, client.get_connection_manager_with_config(config))
                .await
                .map_err(|_| anyhow::anyhow!("no answer within {} ms", timeout.as_millis()))
                .and_then(|connected| connected.map_err(anyhow::Error::from))
                .with_context(|| format!("serve config `state_store`: cannot reach {url}"))?;
        Ok(Self {
            connection,
            timeout,
            ttl,
        })
    }

    fn key(session_key: &str) -> String {
        format!("{KEY_PREFIX}{session_key}")
    }

    fn ttl_ms(&self) -> u64 {
        u64::try_from(self.ttl.as_millis()).unwrap_or(u64::MAX)
    }

    /// Runs one call within the timeout.
    async fn call<T>(
        &self,
        what: &str,
        call: impl std::future::Future<Output = redis::RedisResult<T>>,
    ) -> Result<T, StoreError> {
        match tokio::time::timeout(self.timeout, call).await {
            Ok(Ok(value)) => Ok(value),
            Ok(Err(error)) => Err(StoreError(format!("failed to {what}: {error}"))),
            Err(_) => Err(StoreError(format!(
                "did not answer within {} ms (`state_store_timeout_ms`) to {what}",
                self.timeout.as_millis()
            ))),
        }
    }

    /// The stored session's version, renewing its TTL; `None` when there is none.
    pub async fn version(&self, session_key: &str) -> Result<Option<u64>, StoreError> {
        let mut connection = self.connection.clone();
        let stored: Option<String> = self
            .call(
                "read a session's version",
                Script::new(TOUCH)
                    .key(Self::key(session_key))
                    .arg(self.ttl_ms())
                    .invoke_async(&mut connection),
            )
            .await?;
        stored.map(|v| parse_version(&v)).transpose()
    }

    pub async fn load(&self, session_key: &str) -> Result<Option<StoredSession>, StoreError> {
        let mut connection = self.connection.clone();
        let (version, state): (Option<String>, Option<Vec<u8>>) = self
            .call(
                "read a session",
                redis::cmd("HMGET")
                    .arg(Self::key(session_key))
                    .arg("version")
                    .arg("state")
                    .query_async(&mut connection),
            )
            .await?;
        match (version, state) {
            (Some(version), Some(state)) => Ok(Some(StoredSession {
                version: parse_version(&version)?,
                state,
            })),
            _ => Ok(None),
        }
    }

    /// Writes `state` as version `version`, if the stored version is `expected` (`None`: if
    /// there is no such session yet).
    pub async fn write(
        &self,
        session_key: &str,
        expected: Option<u64>,
        version: u64,
        state: &[u8],
    ) -> Result<Written, StoreError> {
        let mut connection = self.connection.clone();
        let written: i64 = self
            .call(
                "write a session",
                Script::new(COMPARE_AND_SET)
                    .key(Self::key(session_key))
                    .arg(expected.map(|v| v.to_string()).unwrap_or_default())
                    .arg(version.to_string())
                    .arg(state)
                    .arg(self.ttl_ms())
                    .invoke_async(&mut connection),
            )
            .await?;
        Ok(if written == 1 {
            Written::Done
        } else {
            Written::Conflict
        })
    }

    pub async fn delete(&self, session_key: &str) -> Result<(), StoreError> {
        let mut connection = self.connection.clone();
        self.call("delete a session", async {
            connection.del::<_, ()>(Self::key(session_key)).await
        })
        .await
    }
}

fn parse_version(text: &str) -> Result<u64, StoreError> {
    text.parse().map_err(|_| {
        StoreError(format!(
            "holds a session version {text:?} that is no number"
        ))
    })
}
