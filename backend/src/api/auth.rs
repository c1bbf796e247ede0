//! Access: two roles, each with its token. The operator's token (random
//! unless given) may do everything; a viewer's token (`--viewer-token`)
//! may watch (telemetry, logs, frames, runs, maps) and press the E-STOP,
//! which is open to every authenticated client: anything else that
//! changes something answers 403 to a viewer. The console's
//! `/?token=...` is exchanged for an HttpOnly, SameSite=Strict cookie; API
//! clients may send `Authorization: Bearer TOKEN` instead (the scheme in
//! any case). Every `/api` route but health needs one of them, the
//! WebSocket upgrade included.

use super::error::ApiError;
use super::state::AppState;
use axum::extract::{Request, State};
use axum::http::{header, HeaderMap, Method, StatusCode};
use axum::middleware::Next;
use axum::response::Response;

pub const COOKIE: &str = "comeback_token";

/// A fresh random token: 128 bits, hex.
pub fn new_token() -> String {
    let bytes: [u8; 16] = rand::random();
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Compares without an early exit, so timing says nothing about the token.
pub fn same(a: &str, b: &str) -> bool {
    a.len() == b.len()
        && a.bytes()
            .zip(b.bytes())
            .fold(0u8, |acc, (x, y)| acc | (x ^ y))
            == 0
}

/// Who may do what.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Role {
    Viewer,
    Operator,
}

impl Role {
    pub fn name(self) -> &'static str {
        match self {
            Role::Viewer => "viewer",
            Role::Operator => "operator",
        }
    }
}

/// Whether the request's headers carry the token (cookie or bearer).
pub fn authorized(headers: &HeaderMap, token: &str) -> bool {
    presented(headers).iter().any(|t| same(t, token))
}

/// The highest role the request's tokens give.
pub fn role(headers: &HeaderMap, state: &AppState) -> Option<Role> {
    let tokens = presented(headers);
    if tokens.iter().any(|t| same(t, &state.token)) {
        return Some(Role::Operator);
    }
    let viewer = state.viewer_token.as_deref()?;
    tokens
        .iter()
        .any(|t| same(t, viewer))
        .then_some(Role::Viewer)
}

/// The role a token gives, if any.
pub fn role_of_token(token: &str, state: &AppState) -> Option<Role> {
    if same(token, &state.token) {
        Some(Role::Operator)
    } else if state
        .viewer_token
        .as_deref()
        .is_some_and(|v| same(token, v))
    {
        Some(Role::Viewer)
    } else {
        None
    }
}

/// What a viewer may not do: every change but the E-STOP itself.
pub fn needs_operator(method: &Method, path: &str) -> bool {
    let reads = matches!(*method, Method::GET | Method::HEAD | Method::OPTIONS);
    // Inside the `/api` nest the path arrives without its prefix.
    !reads && !matches!(path, "/estop" | "/api/estop")
}

fn presented(headers: &HeaderMap) -> Vec<String> {
    let mut out = Vec::new();
    if let Some(v) = headers
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
    {
        // The scheme is case-insensitive (RFC 9110 11.1).
        if let Some((scheme, t)) = v.trim().split_once(' ') {
            if scheme.eq_ignore_ascii_case("bearer") {
                out.push(t.trim().to_string());
            }
        }
    }
    for v in headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
    {
        for part in v.split(';') {
            if let Some((k, val)) = part.trim().split_once('=') {
                if k == COOKIE {
                    out.push(val.to_string());
                }
            }
        }
    }
    out
}

/// Middleware for the protected routes.
pub async fn require_token(
    State(state): State<AppState>,
    req: Request,
    next: Next,
) -> Result<Response, ApiError> {
    match role(req.headers(), &state) {
        None => Err(ApiError::unauthorized()),
        Some(Role::Viewer) if needs_operator(req.method(), req.uri().path()) => Err(ApiError::new(
            StatusCode::FORBIDDEN,
            "forbidden",
            "this needs the operator token; a viewer may watch and press the E-STOP",
        )),
        Some(_) => Ok(next.run(req).await),
    }
}

/// The cookie that carries the token for the console (`Secure` when served
/// over TLS, so it never travels in clear).
pub fn cookie(token: &str, secure: bool) -> String {
    let secure = if secure { "; Secure" } else { "" };
    format!("{COOKIE}={token}; HttpOnly; SameSite=Strict; Path=/{secure}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_long_random_hex_and_compare_exactly() {
        let a = new_token();
        assert_eq!(a.len(), 32);
        assert!(a.bytes().all(|b| b.is_ascii_hexdigit()));
        assert_ne!(a, new_token());
        assert!(same(&a, &a.clone()));
        assert!(!same(&a, &a[..31]));
        assert!(!same("abc", "abd"));
    }

    #[test]
    fn bearer_is_case_insensitive_and_cookies_are_read() {
        let mut h = HeaderMap::new();
        h.insert(header::AUTHORIZATION, "bEaReR  tok-1".parse().expect("v"));
        h.insert(
            header::COOKIE,
            "a=b; comeback_token=tok-2".parse().expect("v"),
        );
        assert_eq!(
            presented(&h),
            vec!["tok-1".to_string(), "tok-2".to_string()]
        );
        h.insert(header::AUTHORIZATION, "Basic tok-1".parse().expect("v"));
        assert_eq!(presented(&h), vec!["tok-2".to_string()]);
    }

    #[test]
    fn a_viewer_may_read_and_press_estop_only() {
        assert!(!needs_operator(&Method::GET, "/telemetry"));
        assert!(!needs_operator(&Method::POST, "/estop"));
        assert!(!needs_operator(&Method::POST, "/api/estop"));
        for path in [
            "/estop/clear",
            "/mission/start",
            "/maps/x/activate",
            "/calibration",
        ] {
            assert!(needs_operator(&Method::POST, path), "{path}");
        }
        assert!(needs_operator(&Method::PUT, "/maps/x"));
        assert!(
            needs_operator(&Method::PUT, "/maps/estop"),
            "a map named estop"
        );
    }
}
