//! The snapshot format: one session's state, bound to the model it was tracked with.
//!
//! ```text
//! magic "MCMOTSES" | version u32 LE | model SHA-256 (32) | payload length u64 LE
//! | payload (CBOR of `SessionState`) | trailer (32) over everything before it
//! ```
//!
//! The trailer is a SHA-256, or with `snapshot_key` set an HMAC-SHA256 under it (`seal`).
//! The version comes first because a later version may lay out the rest differently; the
//! trailer is checked before the model, so a flipped byte is called corrupt, not foreign.
use super::seal::{SnapshotSeal, Verdict};
use crate::serve::error::ApiError;
use crate::serve::session_key::is_valid_session_id;
use crate::serve::session_registry::SessionRecord;
use crate::track::motion_state::MotionState;
use crate::track::online::Association;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::Path;

const MAGIC: &[u8; 8] = b"MCMOTSES";
/// Bumped whenever `SessionState` or anything in it changes shape. Version 2 added the
/// session's last timestamp and its count of timesteps with a missing camera; version 3 its
/// last answer.
pub const FORMAT_VERSION: u32 = 3;
/// The oldest version this server reads: what later versions added has serde defaults (a
/// version-1 session has sent no timestamps and missed no camera; before version 3, no last
/// answer was kept).
pub const OLDEST_READABLE_VERSION: u32 = 1;
const HEADER_LEN: usize = 8 + 4 + 32 + 8;
const CHECKSUM_LEN: usize = 32;
pub const MEDIA_TYPE: &str = "application/octet-stream";

/// What a snapshot is bound to: the SHA-256 of the checkpoint file served.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelIdentity(pub [u8; 32]);

impl ModelIdentity {
    pub fn of_checkpoint(path: &Path) -> Result<Self> {
        let mut file = std::fs::File::open(path)
            .with_context(|| format!("cannot read model {}", path.display()))?;
        let mut hasher = Sha256::new();
        let mut buffer = vec![0u8; 1 << 20];
        loop {
            let read = file
                .read(&mut buffer)
                .with_context(|| format!("cannot read model {}", path.display()))?;
            if read == 0 {
                break;
            }
            hasher.update(&buffer[..read]);
        }
        Ok(Self(hasher.finalize().into()))
    }

    pub fn hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// Everything a session is: its public record (id, owner, cameras, area, last timestep and
/// tracks) and its association's state. The scene cache is not in it: the worker rebuilds
/// it from the cameras and the area.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SessionState {
    pub record: SessionRecord,
    pub tracker: Association,
    /// The motion features of the session's last step (a model with association heads).
    #[serde(default)]
    pub motion: Option<MotionState>,
}

/// Why a snapshot is refused; each is a 422 with its own code.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SnapshotError {
    Truncated {
        expected: usize,
        got: usize,
    },
    NotASnapshot,
    Version(u32),
    Corrupt,
    /// A server with a key got a snapshot with a plain checksum.
    Unsigned,
    /// A server with a key got a snapshot its key did not sign.
    Forged,
    ForeignModel {
        snapshot: String,
        served: String,
    },
    Undecodable(String),
    BadSessionId(String),
}

impl std::fmt::Display for SnapshotError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Truncated { expected, got } => write!(
                f,
                "the snapshot is truncated: {got} bytes of the {expected} its header announces"
            ),
            Self::NotASnapshot => write!(
                f,
                "not a session snapshot: it does not start with the snapshot magic"
            ),
            Self::Version(version) => write!(
                f,
                "snapshot format version {version}; this server reads versions \
                 {OLDEST_READABLE_VERSION} to {FORMAT_VERSION}"
            ),
            Self::Corrupt => write!(
                f,
                "the snapshot's checksum does not match: it is corrupt (or it was signed with \
                 a `snapshot_key`, which this server has none of)"
            ),
            Self::Unsigned => write!(
                f,
                "the snapshot is not signed: it was made by a server without `snapshot_key`, \
                 and this server takes only snapshots signed with its own key"
            ),
            Self::Forged => write!(
                f,
                "the snapshot is not signed by this service's `snapshot_key`: it was edited, \
                 corrupted, or signed with another key"
            ),
            Self::ForeignModel { snapshot, served } => write!(
                f,
                "the snapshot was tracked with model sha256 {snapshot}; this server serves \
                 {served}"
            ),
            Self::Undecodable(why) => write!(f, "the snapshot's session state is invalid: {why}"),
            Self::BadSessionId(id) => write!(
                f,
                "the snapshot's session id {id:?} is not 1 to 64 letters, digits, '-' or '_'"
            ),
        }
    }
}

impl From<SnapshotError> for ApiError {
    fn from(error: SnapshotError) -> Self {
        let code = match error {
            SnapshotError::Truncated { .. } => "snapshot_truncated",
            SnapshotError::NotASnapshot | SnapshotError::Undecodable(_) => "snapshot_invalid",
            SnapshotError::Version(_) => "snapshot_version",
            SnapshotError::Corrupt => "snapshot_corrupt",
            SnapshotError::Unsigned | SnapshotError::Forged => "snapshot_forged",
            SnapshotError::ForeignModel { .. } => "snapshot_foreign_model",
            SnapshotError::BadSessionId(_) => "snapshot_invalid",
        };
        ApiError::invalid(code, "body", error.to_string())
    }
}

pub fn encode(state: &SessionState, seal: &SnapshotSeal) -> Result<Vec<u8>> {
    let mut payload = Vec::new();
    ciborium::into_writer(state, &mut payload).context("cannot serialize the session's state")?;
    let mut bytes = Vec::with_capacity(HEADER_LEN + payload.len() + CHECKSUM_LEN);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&seal.model.0);
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&payload);
    let trailer = seal.trailer(&bytes);
    bytes.extend_from_slice(&trailer);
    Ok(bytes)
}

/// The `N` bytes at `at` of a header whose length was checked.
fn header_field<const N: usize>(bytes: &[u8], at: usize) -> [u8; N] {
    let mut field = [0; N];
    field.copy_from_slice(&bytes[at..at + N]);
    field
}

pub fn decode(bytes: &[u8], seal: &SnapshotSeal) -> Result<SessionState, SnapshotError> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(if MAGIC.starts_with(bytes) {
            SnapshotError::Truncated {
                expected: HEADER_LEN + CHECKSUM_LEN,
                got: bytes.len(),
            }
        } else {
            SnapshotError::NotASnapshot
        });
    }
    if bytes.len() < HEADER_LEN {
        return Err(SnapshotError::Truncated {
            expected: HEADER_LEN + CHECKSUM_LEN,
            got: bytes.len(),
        });
    }
    let version = u32::from_le_bytes(header_field(bytes, 8));
    if !(OLDEST_READABLE_VERSION..=FORMAT_VERSION).contains(&version) {
        return Err(SnapshotError::Version(version));
    }
    let snapshot_model: [u8; 32] = header_field(bytes, 12);
    let payload_len = u64::from_le_bytes(header_field(bytes, 44));
    let expected = usize::try_from(payload_len)
        .ok()
        .and_then(|n| n.checked_add(HEADER_LEN + CHECKSUM_LEN));
    match expected {
        Some(expected) if expected == bytes.len() => {}
        Some(expected) if expected > bytes.len() => {
            return Err(SnapshotError::Truncated {
                expected,
                got: bytes.len(),
            })
        }
        // A length past any memory, or bytes after the checksum: the header was altered.
        _ => return Err(SnapshotError::Corrupt),
    }
    let (body, trailer) = bytes.split_at(bytes.len() - CHECKSUM_LEN);
    match seal.verify(body, trailer) {
        Verdict::Sealed => {}
        Verdict::Corrupt => return Err(SnapshotError::Corrupt),
        Verdict::Unsigned => return Err(SnapshotError::Unsigned),
        Verdict::Forged => return Err(SnapshotError::Forged),
    }
    if snapshot_model != seal.model.0 {
        return Err(SnapshotError::ForeignModel {
            snapshot: ModelIdentity(snapshot_model).hex(),
            served: seal.model.hex(),
        });
    }
    let state: SessionState = ciborium::from_reader(&body[HEADER_LEN..])
        .map_err(|e| SnapshotError::Undecodable(e.to_string()))?;
    // Session ids name files in `state_dir` and keys in the store: a plain name only.
    if !is_valid_session_id(&state.record.id) {
        return Err(SnapshotError::BadSessionId(state.record.id));
    }
    Ok(state)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::SceneConfig;
    use crate::track::{QueriesConfig, Tracker};

    const MODEL: ModelIdentity = ModelIdentity([7; 32]);

    fn plain() -> SnapshotSeal {
        SnapshotSeal::unkeyed(MODEL)
    }

    fn keyed() -> SnapshotSeal {
        SnapshotSeal {
            model: MODEL,
            key: Some(super::super::seal::SnapshotKey::new("a-key-of-16-bytes+")),
        }
    }

    fn state() -> SessionState {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let scene = SceneConfig::read(&root.join("configs/scenes/wildtrack.toml")).unwrap();
        let cameras = scene
            .load_cameras(&scene.calibration_root().unwrap())
            .unwrap();
        let mut record = SessionRecord::new("00ff".into(), None, cameras[..2].to_vec(), scene.area);
        record.owner = Some("ab".repeat(32));
        SessionState {
            record,
            tracker: Association::Queries(Tracker::new(QueriesConfig::default())),
            motion: None,
        }
    }

    #[test]
    fn a_snapshot_reads_back_to_the_same_bytes() {
        let bytes = encode(&state(), &plain()).unwrap();
        let back = decode(&bytes, &plain()).unwrap();
        assert_eq!(back.record.owner, state().record.owner);
        assert_eq!(*back.record.cameras, *state().record.cameras);
        assert_eq!(encode(&back, &plain()).unwrap(), bytes);
    }

    #[test]
    fn every_flipped_byte_and_every_truncation_is_refused() {
        let bytes = encode(&state(), &plain()).unwrap();
        for at in 0..bytes.len() {
            let mut flipped = bytes.clone();
            flipped[at] ^= 0x20;
            assert!(decode(&flipped, &plain()).is_err(), "byte {at} flipped");
        }
        for len in 0..bytes.len() {
            let error = decode(&bytes[..len], &plain()).unwrap_err();
            if len >= MAGIC.len() {
                assert!(
                    matches!(error, SnapshotError::Truncated { .. }),
                    "{len} bytes: {error}"
                );
            }
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert_eq!(
            decode(&longer, &plain()).unwrap_err(),
            SnapshotError::Corrupt
        );
    }

    #[test]
    fn version_model_and_ids_are_checked_and_named() {
        let mut future = encode(&state(), &plain()).unwrap();
        future[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
        assert_eq!(
            decode(&future, &plain()).unwrap_err(),
            SnapshotError::Version(FORMAT_VERSION + 1)
        );
        let error = decode(
            &encode(&state(), &plain()).unwrap(),
            &SnapshotSeal::unkeyed(ModelIdentity([8; 32])),
        )
        .unwrap_err();
        assert!(error.to_string().contains(&"07".repeat(32)), "{error}");
        assert_eq!(ApiError::from(error).code, "snapshot_foreign_model");
        let mut escaping = state();
        escaping.record.id = "../../etc/passwd".into();
        assert!(matches!(
            decode(&encode(&escaping, &plain()).unwrap(), &plain()).unwrap_err(),
            SnapshotError::BadSessionId(_)
        ));
    }

    #[test]
    fn a_keyed_server_takes_only_snapshots_its_key_signed() {
        // One state for both: each `state()` stamps its own creation time.
        let state = state();
        let signed = encode(&state, &keyed()).unwrap();
        assert_eq!(
            signed.len(),
            encode(&state, &plain()).unwrap().len(),
            "one layout"
        );
        assert!(decode(&signed, &keyed()).is_ok());
        let error = decode(&encode(&state, &plain()).unwrap(), &keyed()).unwrap_err();
        assert_eq!(error, SnapshotError::Unsigned);
        assert_eq!(ApiError::from(error).code, "snapshot_forged");
        // A forger without the key: one payload byte changed, the checksum recomputed.
        let mut edited = signed[..signed.len() - CHECKSUM_LEN].to_vec();
        edited[HEADER_LEN + 3] ^= 0x01;
        let checksum = Sha256::digest(&edited);
        edited.extend_from_slice(&checksum);
        assert_eq!(
            decode(&edited, &keyed()).unwrap_err(),
            SnapshotError::Unsigned
        );
        let mut flipped = signed.clone();
        flipped[HEADER_LEN + 3] ^= 0x01;
        assert_eq!(
            decode(&flipped, &keyed()).unwrap_err(),
            SnapshotError::Forged
        );
        assert_eq!(
            decode(&signed, &plain()).unwrap_err(),
            SnapshotError::Corrupt
        );
    }
}
