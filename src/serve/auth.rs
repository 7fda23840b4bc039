//! Bearer tokens (`auth_tokens`): with any configured, every `/v1/...` request needs one, and
//! a session belongs to the token that opened it. A token is only ever held as its SHA-256
//! digest past start-up, compared in constant time, and never logged; a session's owner is the
//! digest in hex, so a persisted session record holds no secret. With `snapshot_key` set the
//! owner is the token's HMAC-SHA256 under the key instead: the same on every replica that
//! shares the key, and not brute-forceable offline by whoever holds a snapshot. The
//! middleware that asks for a token is `middleware::require_token`.
use super::persist::seal::SnapshotKey;
use anyhow::{bail, Result};
use axum::http::HeaderValue;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// The configured tokens. Its `Debug` shows how many there are, never what they are.
#[derive(Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct AuthTokens(pub Vec<String>);

impl std::fmt::Debug for AuthTokens {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "AuthTokens({} redacted)", self.0.len())
    }
}

impl AuthTokens {
    /// A token must be sendable as `Authorization: Bearer <token>` and listable comma-separated.
    pub fn validate(&self) -> Result<()> {
        for (index, token) in self.0.iter().enumerate() {
            if token.is_empty() {
                bail!("token {index} is empty");
            }
            if let Some(bad) = token.chars().find(|c| !c.is_ascii_graphic() || *c == ',') {
                bail!("token {index} holds {bad:?}: tokens are visible ASCII without commas");
            }
        }
        Ok(())
    }
}

/// Who sent a request: the owner of the sessions it may reach. `None` when auth is off.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Caller {
    pub owner: Option<String>,
}

/// The digests of the configured tokens, and the key owners are digested with.
pub struct Authenticator {
    digests: Vec<[u8; 32]>,
    owner_key: Option<SnapshotKey>,
}

fn digest(token: &[u8]) -> [u8; 32] {
    Sha256::digest(token).into()
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Why a `/v1` request is refused; the `error` attribute of its WWW-Authenticate (RFC 6750).
pub enum Refusal {
    Missing,
    Invalid,
}

impl Authenticator {
    pub fn new(tokens: &AuthTokens, owner_key: Option<&SnapshotKey>) -> Self {
        Self {
            digests: tokens.0.iter().map(|t| digest(t.as_bytes())).collect(),
            owner_key: owner_key.cloned(),
        }
    }

    pub fn enabled(&self) -> bool {
        !self.digests.is_empty()
    }

    /// Compares against every configured digest, with no early exit, so the time taken says
    /// nothing about which token (or how much of one) matched.
    pub fn caller(&self, authorization: Option<&HeaderValue>) -> Result<Caller, Refusal> {
        let presented = authorization
            .and_then(|value| value.to_str().ok())
            .and_then(|value| {
                let (scheme, token) = value.trim().split_once(' ')?;
                scheme.eq_ignore_ascii_case("bearer").then(|| token.trim())
            })
            .ok_or(Refusal::Missing)?;
        let token = presented.as_bytes();
        let presented = digest(token);
        let mut matched = false;
        for known in &self.digests {
            matched |= constant_time_eq::constant_time_eq(known, &presented);
        }
        if matched {
            let owner = match &self.owner_key {
                Some(key) => key.mac(token),
                None => presented,
            };
            Ok(Caller {
                owner: Some(hex(&owner)),
            })
        } else {
            Err(Refusal::Invalid)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bearer(token: &str) -> HeaderValue {
        HeaderValue::from_str(&format!("Bearer {token}")).unwrap()
    }

    #[test]
    fn only_configured_tokens_pass_and_each_has_its_own_owner() {
        let auth = Authenticator::new(&AuthTokens(vec!["alpha".into(), "beta".into()]), None);
        let a = auth.caller(Some(&bearer("alpha"))).ok().unwrap();
        let b = auth.caller(Some(&bearer("beta"))).ok().unwrap();
        assert_ne!(a, b);
        assert_eq!(a.owner.as_deref().unwrap().len(), 64);
        assert!(!a.owner.as_deref().unwrap().contains("alpha"));
        assert!(auth.caller(Some(&bearer("alph"))).is_err());
        assert!(auth.caller(Some(&bearer(""))).is_err());
        assert!(auth
            .caller(Some(&HeaderValue::from_static("Basic alpha")))
            .is_err());
        assert!(auth.caller(None).is_err());
    }

    #[test]
    fn with_a_key_owners_are_keyed_digests_the_same_on_every_replica() {
        let tokens = AuthTokens(vec!["alpha".into()]);
        let key = SnapshotKey::new("shared-by-replicas");
        let owner = |key: Option<&SnapshotKey>| {
            Authenticator::new(&tokens, key)
                .caller(Some(&bearer("alpha")))
                .ok()
                .unwrap()
                .owner
                .unwrap()
        };
        let plain = owner(None);
        assert_eq!(plain, hex(&digest(b"alpha")));
        let keyed = owner(Some(&key));
        assert_ne!(keyed, plain);
        assert_eq!(keyed.len(), 64);
        assert_eq!(keyed, owner(Some(&SnapshotKey::new("shared-by-replicas"))));
        assert_ne!(keyed, owner(Some(&SnapshotKey::new("another-replica-key"))));
        let keyed_auth = Authenticator::new(&tokens, Some(&key));
        assert!(keyed_auth.caller(Some(&bearer("beta"))).is_err());
    }

    #[test]
    fn empty_or_unsendable_tokens_are_named_and_debug_hides_them() {
        let err = AuthTokens(vec!["ok".into(), String::new()])
            .validate()
            .unwrap_err();
        assert!(err.to_string().contains("token 1 is empty"), "{err}");
        assert!(AuthTokens(vec!["a b".into()]).validate().is_err());
        let tokens = AuthTokens(vec!["secret-value".into()]);
        assert!(!format!("{tokens:?}").contains("secret"));
    }
}
