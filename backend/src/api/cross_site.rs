//! Requests from other sites and other names: a page on another origin
//! must not be able to drive the rover through the operator's browser
//! (which carries the console's cookie everywhere), and a DNS name that
//! was pointed at the rover (rebinding) must not reach it either.
//!
//! - `Host` must be an IP address, `localhost`, or a name given with
//!   `--allow-host`; otherwise 421 `bad_host`.
//! - A request that changes something (any method but GET, HEAD and
//!   OPTIONS) and is authenticated by the cookie (no `Authorization`
//!   header, which other sites cannot set) needs `Content-Type:
//!   application/json` or the console's `X-Comeback` header: both force a
//!   CORS preflight that this server never answers. Otherwise 415
//!   `needs_json`.
//! - When `Origin` is present on such a request or on the WebSocket
//!   upgrade, it must be this server's own origin (`http(s)://` + Host);
//!   otherwise 403 `cross_origin`.

use super::error::ApiError;
use super::state::AppState;
use axum::extract::{Request, State};
use axum::http::{header, Method, StatusCode};
use axum::middleware::Next;
use axum::response::Response;

/// The header the console sends with every change.
pub const CONSOLE_HEADER: &str = "x-comeback";

/// The host part of a `Host` value (`[v6]:port`, `v4:port`, `name:port`).
fn host_name(host: &str) -> &str {
    if let Some(rest) = host.strip_prefix('[') {
        return rest.split(']').next().unwrap_or("");
    }
    match host.rsplit_once(':') {
        Some((h, port)) if port.bytes().all(|b| b.is_ascii_digit()) => h,
        _ => host,
    }
}

/// Whether `host` (a `Host` header value) is one this server answers to.
pub fn host_allowed(host: &str, allowed: &[String]) -> bool {
    let name = host_name(host);
    name.parse::<std::net::IpAddr>().is_ok()
        || name.eq_ignore_ascii_case("localhost")
        || allowed
            .iter()
            .any(|a| host_name(a).eq_ignore_ascii_case(name))
}

fn changes_something(method: &Method) -> bool {
    !matches!(*method, Method::GET | Method::HEAD | Method::OPTIONS)
}

/// The middleware, on every route.
pub async fn guard(
    State(state): State<AppState>,
    req: Request,
    next: Next,
) -> Result<Response, ApiError> {
    let headers = req.headers();
    let host = headers.get(header::HOST).and_then(|v| v.to_str().ok());
    if let Some(host) = host {
        if !host_allowed(host, &state.allowed_hosts) {
            return Err(ApiError::new(
                StatusCode::MISDIRECTED_REQUEST,
                "bad_host",
                format!("Host {host:?} is not an address of this server (start it with --allow-host {})", host_name(host)),
            ));
        }
    }
    let change = changes_something(req.method());
    let upgrade = headers.contains_key(header::UPGRADE);
    if change || upgrade {
        if let Some(origin) = headers.get(header::ORIGIN) {
            let origin = origin.to_str().unwrap_or("");
            let own = host.is_some_and(|h| {
                origin.eq_ignore_ascii_case(&format!("http://{h}"))
                    || origin.eq_ignore_ascii_case(&format!("https://{h}"))
            });
            if !own {
                return Err(ApiError::new(
                    StatusCode::FORBIDDEN,
                    "cross_origin",
                    format!(
                        "requests from {origin:?} are refused: open the console from this server"
                    ),
                ));
            }
        }
    }
    // Only the cookie travels cross-site by itself; without one the
    // request is the token check's to refuse.
    let by_cookie =
        !headers.contains_key(header::AUTHORIZATION) && headers.contains_key(header::COOKIE);
    if change && by_cookie {
        let json = headers
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|v| {
                v.trim()
                    .to_ascii_lowercase()
                    .starts_with("application/json")
            });
        if !json && !headers.contains_key(CONSOLE_HEADER) {
            return Err(ApiError::new(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                "needs_json",
                "a change needs Content-Type: application/json (or the X-Comeback header)",
            ));
        }
    }
    Ok(next.run(req).await)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hosts_are_addresses_localhost_or_allowed_names() {
        let allowed = vec!["rover.local".to_string()];
        for ok in [
            "127.0.0.1:8080",
            "192.168.4.1",
            "[::1]:8080",
            "localhost:8080",
            "ROVER.local:443",
        ] {
            assert!(host_allowed(ok, &allowed), "{ok}");
        }
        for bad in [
            "evil.example:8080",
            "rover.local.evil.example",
            "localhost.evil",
        ] {
            assert!(!host_allowed(bad, &allowed), "{bad}");
        }
    }
}
