//! What a snapshot is sealed with: the model it is bound to and, with `snapshot_key` set, the
//! key its trailer is an HMAC-SHA256 under. Without a key the trailer is a plain SHA-256,
//! which catches accidents but not edits: anyone can recompute it. With one, only a server
//! holding the key can make a snapshot another such server takes, and session owners are
//! keyed digests of their tokens, which a snapshot's holder cannot brute-force offline.
use super::snapshot::ModelIdentity;
use anyhow::{bail, Result};
use hmac::{Hmac, KeyInit, Mac};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// Shorter keys are guessable; 16 bytes is 128 bits of a random key.
pub const MIN_KEY_BYTES: usize = 16;

type HmacSha256 = Hmac<Sha256>;

/// `snapshot_key`: a secret shared by the replicas that trade sessions. Its `Debug` never
/// shows it.
#[derive(Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct SnapshotKey(String);

impl std::fmt::Debug for SnapshotKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SnapshotKey(redacted)")
    }
}

impl SnapshotKey {
    pub fn new(key: impl Into<String>) -> Self {
        Self(key.into())
    }

    pub fn validate(&self) -> Result<()> {
        let len = self.0.len();
        if len < MIN_KEY_BYTES {
            bail!("must be at least {MIN_KEY_BYTES} bytes, got {len}");
        }
        Ok(())
    }

    /// HMAC-SHA256 of `data` under this key.
    pub fn mac(&self, data: &[u8]) -> [u8; 32] {
        let mut mac = self.hmac();
        mac.update(data);
        mac.finalize().into_bytes().into()
    }

    /// Whether `tag` is this key's MAC of `data`, compared in constant time.
    pub fn verifies(&self, data: &[u8], tag: &[u8]) -> bool {
        let mut mac = self.hmac();
        mac.update(data);
        mac.verify_slice(tag).is_ok()
    }

    fn hmac(&self) -> HmacSha256 {
        // HMAC takes a key of any length (a long one is hashed first).
        <HmacSha256 as KeyInit>::new_from_slice(self.0.as_bytes())
            .unwrap_or_else(|_| unreachable!("HMAC accepts keys of every length"))
    }
}

/// How a snapshot is checked and made: bound to `model`, signed with `key` if there is one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SnapshotSeal {
    pub model: ModelIdentity,
    pub key: Option<SnapshotKey>,
}

/// What a snapshot's trailer says of the bytes before it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Sealed,
    /// No key is set and the checksum does not match (or it was signed with a key).
    Corrupt,
    /// A key is set and the trailer is a plain checksum: made by a server without the key.
    Unsigned,
    /// A key is set and the trailer is neither its MAC nor a plain checksum.
    Forged,
}

impl SnapshotSeal {
    pub fn unkeyed(model: ModelIdentity) -> Self {
        Self { model, key: None }
    }

    pub fn trailer(&self, body: &[u8]) -> [u8; 32] {
        match &self.key {
            Some(key) => key.mac(body),
            None => Sha256::digest(body).into(),
        }
    }

    pub fn verify(&self, body: &[u8], trailer: &[u8]) -> Verdict {
        let checksum_matches = || Sha256::digest(body).as_slice() == trailer;
        match &self.key {
            None if checksum_matches() => Verdict::Sealed,
            None => Verdict::Corrupt,
            Some(key) if key.verifies(body, trailer) => Verdict::Sealed,
            Some(_) if checksum_matches() => Verdict::Unsigned,
            Some(_) => Verdict::Forged,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODEL: ModelIdentity = ModelIdentity([7; 32]);

    #[test]
    fn a_keyed_seal_takes_only_its_own_macs() {
        let keyed = SnapshotSeal {
            model: MODEL,
            key: Some(SnapshotKey::new("0123456789abcdef")),
        };
        let other = SnapshotSeal {
            model: MODEL,
            key: Some(SnapshotKey::new("0123456789abcdeF")),
        };
        let plain = SnapshotSeal::unkeyed(MODEL);
        let body = b"session state";
        assert_eq!(keyed.verify(body, &keyed.trailer(body)), Verdict::Sealed);
        assert_eq!(keyed.verify(body, &plain.trailer(body)), Verdict::Unsigned);
        assert_eq!(keyed.verify(body, &other.trailer(body)), Verdict::Forged);
        assert_eq!(plain.verify(body, &plain.trailer(body)), Verdict::Sealed);
        assert_eq!(plain.verify(body, &keyed.trailer(body)), Verdict::Corrupt);
        assert_ne!(keyed.trailer(body), other.trailer(body));
    }

    #[test]
    fn short_keys_are_refused_and_debug_hides_the_key() {
        let err = SnapshotKey::new("short").validate().unwrap_err();
        assert!(err.to_string().contains("16 bytes"), "{err}");
        let key = SnapshotKey::new("a-secret-long-enough");
        key.validate().unwrap();
        assert!(!format!("{key:?}").contains("secret"));
    }
}
