//! Session ids and the keys the server files sessions under. An id is unique only within the
//! token that opened it: two tokens may pick the same id and neither can learn of the other's
//! session, so the registry, the worker, `state_dir` and the store all use the key, which puts
//! the owner before the id. With auth off, the key is the id.
use super::error::ApiError;
use axum::http::HeaderMap;
use rand::RngCore;

/// The header a client or a router may set on `POST /v1/sessions` (and on a restore) to name
/// the session before it exists; the proxy hashes on it (deploy/haproxy.cfg).
pub const SESSION_ID_HEADER: &str = "x-mcmot-session-id";
pub const MAX_SESSION_ID_LEN: usize = 64;
/// Ids hold no '.', so the owner and the id of a key never run into each other.
const KEY_SEPARATOR: char = '.';

/// The key of the session a request's path names, as its caller may reach it; put on the
/// request by `middleware::require_token`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SessionKey(pub String);

/// A path segment that is an action, not an id (`POST /v1/sessions/restore`).
const RESERVED_ID: &str = "restore";

/// Session ids name files in `state_dir` and keys in the store: a plain name only.
pub fn is_valid_session_id(id: &str) -> bool {
    id != RESERVED_ID
        && (1..=MAX_SESSION_ID_LEN).contains(&id.len())
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

/// 128 random bits from the OS-seeded CSPRNG, as hex: unguessable, so the id is the capability.
pub fn new_session_id() -> String {
    let mut bytes = [0u8; 16];
    rand::rng().fill_bytes(&mut bytes);
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The key of session `id` of `owner` (`None` with auth off).
pub fn session_key(owner: Option<&str>, id: &str) -> String {
    match owner {
        Some(owner) => format!("{owner}{KEY_SEPARATOR}{id}"),
        None => id.to_owned(),
    }
}

/// The id a client knows its session by: the key without its owner. Errors name only this.
pub fn public_id(key: &str) -> &str {
    key.rsplit(KEY_SEPARATOR).next().unwrap_or(key)
}

/// The id the client chose for a new session, from the body's `session_id` or the
/// `x-mcmot-session-id` header (which must agree when both are there); `None` when it chose
/// none, and the server makes one.
pub fn chosen_session_id(
    body: Option<&str>,
    headers: &HeaderMap,
) -> Result<Option<String>, ApiError> {
    let header = match headers.get(SESSION_ID_HEADER) {
        None => None,
        Some(value) => Some(checked(
            value.to_str().map_err(|_| not_plain(SESSION_ID_HEADER))?,
            SESSION_ID_HEADER,
        )?),
    };
    let body = body.map(|id| checked(id, "session_id")).transpose()?;
    match (body, header) {
        (Some(body), Some(header)) if body != header => Err(ApiError::invalid(
            "invalid_session_id",
            "session_id",
            format!("the body's session_id and the {SESSION_ID_HEADER} header differ"),
        )),
        (body, header) => Ok(body.or(header).map(str::to_owned)),
    }
}

fn checked<'a>(id: &'a str, field: &str) -> Result<&'a str, ApiError> {
    if is_valid_session_id(id) {
        Ok(id)
    } else {
        Err(not_plain(field))
    }
}

fn not_plain(field: &str) -> ApiError {
    ApiError::invalid(
        "invalid_session_id",
        field,
        format!(
            "a session id is 1 to {MAX_SESSION_ID_LEN} letters, digits, '-' or '_', and not \
             `{RESERVED_ID}` (`{field}`)"
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;

    fn with_header(id: &str) -> HeaderMap {
        let mut headers = HeaderMap::new();
        headers.insert(SESSION_ID_HEADER, HeaderValue::from_str(id).unwrap());
        headers
    }

    #[test]
    fn keys_scope_ids_by_owner_and_give_the_id_back() {
        let key = session_key(Some(&"ab".repeat(32)), "rig-1");
        assert_ne!(key, session_key(Some(&"cd".repeat(32)), "rig-1"));
        assert_eq!(public_id(&key), "rig-1");
        assert_eq!(session_key(None, "rig-1"), "rig-1");
        assert_eq!(public_id("rig-1"), "rig-1");
        assert!(is_valid_session_id(&new_session_id()));
    }

    #[test]
    fn chosen_ids_come_from_the_body_or_the_header_and_must_be_plain() {
        let none = HeaderMap::new();
        assert_eq!(chosen_session_id(None, &none).unwrap(), None);
        assert_eq!(
            chosen_session_id(Some("a_1-B"), &none).unwrap().as_deref(),
            Some("a_1-B")
        );
        assert_eq!(
            chosen_session_id(None, &with_header("h"))
                .unwrap()
                .as_deref(),
            Some("h")
        );
        assert!(chosen_session_id(Some("h"), &with_header("h")).is_ok());
        for bad in ["", "a.b", "../x", "a b", "restore", &"x".repeat(65)] {
            let error = chosen_session_id(Some(bad), &none).unwrap_err();
            assert_eq!(
                (error.code, error.field.as_deref()),
                ("invalid_session_id", Some("session_id"))
            );
        }
        let error = chosen_session_id(None, &with_header("a.b")).unwrap_err();
        assert_eq!(error.field.as_deref(), Some(SESSION_ID_HEADER));
        let error = chosen_session_id(Some("a"), &with_header("b")).unwrap_err();
        assert_eq!(error.code, "invalid_session_id");
    }
}
