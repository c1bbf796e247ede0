//! The router: `/api` (token-protected but for health), the console's
//! static files (embedded in the binary, or read from `--web-dir` while
//! developing), and the `/?token=` exchange for the console's cookie.

pub use crate::api::state::AppState;
use crate::api::{self, auth, error::ApiError};
use axum::extract::{DefaultBodyLimit, Query, State};
use axum::http::{header, HeaderMap, StatusCode, Uri};
use axum::response::{IntoResponse, Redirect, Response};
use axum::routing::{get, post, put};
use axum::Router;
use include_dir::{include_dir, Dir};
use std::collections::HashMap;

/// The console, built into the binary so the rover runs one file.
static WEB: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/../web");

/// Bodies larger than this are refused with 413.
pub const MAX_BODY: usize = 1 << 20;

pub fn app(state: AppState) -> Router {
    let protected = Router::new()
        .route("/telemetry", get(api::telemetry::telemetry))
        .route("/config", get(api::telemetry::config))
        .route("/ws", get(api::ws::ws))
        .route("/mission/{action}", post(api::mission::mission))
        .route("/estop", post(api::mission::estop))
        .route("/estop/clear", post(api::mission::estop_clear))
        .route("/runs", get(api::runs::list))
        .route("/runs/{id}", axum::routing::delete(api::runs::delete))
        .route("/runs/{id}/log.jsonl", get(api::runs::log))
        .route("/runs/{id}/telemetry", get(api::runs::telemetry))
        .route("/runs/{id}/frame.jpg", get(api::run_frames::frame))
        .route("/runs/{id}/frames", get(api::run_frames::frames))
        .route("/runs/{id}/{file}", get(api::runs::file))
        .route("/maps", get(api::maps::list))
        .route("/maps/preview", post(api::map_edit::preview))
        .route("/maps/import", post(api::map_edit::import))
        .route(
            "/maps/{name}",
            get(api::maps::get)
                .put(api::map_edit::put)
                .delete(api::map_edit::delete),
        )
        .route("/maps/{name}/activate", post(api::map_edit::activate))
        .route("/maps/{name}/export", get(api::map_edit::export))
        .route("/plan", post(api::map_edit::plan))
        .route("/imagery", get(api::imagery::list))
        .route(
            "/imagery/{name}",
            put(api::imagery::upload).layer(DefaultBodyLimit::max(crate::imagery::MAX_UPLOAD)),
        )
        .route("/imagery/{name}/image.png", get(api::imagery::image))
        .route("/imagery/{name}/tiles/{z}/{x}/{y}", get(api::imagery::tile))
        .route("/camera/frame.jpg", get(api::camera::frame))
        .route("/camera/stream", get(api::camera::stream))
        .route("/camera/detection", get(api::camera::detection))
        .route(
            "/calibration",
            get(api::calibration::get).put(api::calibration::put),
        )
        .route("/calibration/sample", post(api::calibration::sample))
        .route("/calibration/profiles", get(api::calibration::profiles))
        .route(
            "/calibration/profiles/{name}",
            get(api::calibration::get_profile).put(api::calibration::put_profile),
        )
        .route(
            "/calibration/profiles/{name}/activate",
            post(api::calibration::activate),
        )
        .fallback(api_not_found)
        .route_layer(axum::middleware::from_fn_with_state(
            state.clone(),
            auth::require_token,
        ));
    // Added after the auth layer, so the layer does not wrap it.
    let api = protected
        .route("/health", get(api::telemetry::health))
        .route("/session", get(session));
    Router::new()
        .nest("/api", api)
        .route("/", get(index))
        .fallback(static_file)
        .layer(DefaultBodyLimit::max(MAX_BODY))
        .layer(axum::middleware::from_fn(json_errors))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            api::cross_site::guard,
        ))
        .layer(axum::middleware::map_response(security_headers))
        .with_state(state)
}

/// The page policy: scripts, styles, frames and connections from this
/// server only, no inline script (the pages have none), never framed.
/// Inline *styles* stay allowed: the vendored map library positions its
/// panes with them, and a style cannot run code.
pub const CSP: &str = "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; \
     img-src 'self' data: blob:; connect-src 'self'; object-src 'none'; base-uri 'none'; \
     form-action 'self'; frame-ancestors 'none'";

/// Errors that axum or tower-http answer themselves (405, a path that is
/// not UTF-8, a bad Range) come as plain text: under `/api` they are
/// rewritten into the one JSON error body.
async fn json_errors(req: axum::extract::Request, next: axum::middleware::Next) -> Response {
    let api = req.uri().path().starts_with("/api/");
    let r = next.run(req).await;
    let status = r.status();
    let is_json = r
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("application/json"));
    if !api || is_json || !(status.is_client_error() || status.is_server_error()) {
        return r;
    }
    let allow = r.headers().get(header::ALLOW).cloned();
    let text = axum::body::to_bytes(r.into_body(), 4096)
        .await
        .map(|b| String::from_utf8_lossy(&b).trim().to_string())
        .unwrap_or_default();
    let code = match status {
        StatusCode::METHOD_NOT_ALLOWED => "method_not_allowed",
        StatusCode::RANGE_NOT_SATISFIABLE => "range_not_satisfiable",
        StatusCode::UNSUPPORTED_MEDIA_TYPE => "unsupported_media_type",
        s if s.is_server_error() => "internal",
        _ => "bad_request",
    };
    let message = if text.is_empty() {
        status.canonical_reason().unwrap_or("error").to_string()
    } else {
        text
    };
    let mut out = ApiError::new(status, code, message).into_response();
    if let Some(allow) = allow {
        out.headers_mut().insert(header::ALLOW, allow);
    }
    out
}

/// Security headers on every response, API, pages and errors alike.
async fn security_headers(mut r: Response) -> Response {
    let h = r.headers_mut();
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        header::HeaderValue::from_static(CSP),
    );
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        header::HeaderValue::from_static("nosniff"),
    );
    h.insert(
        header::REFERRER_POLICY,
        header::HeaderValue::from_static("no-referrer"),
    );
    h.insert(
        header::X_FRAME_OPTIONS,
        header::HeaderValue::from_static("DENY"),
    );
    r
}

/// `GET /api/session`: the caller's role (the console hides what a viewer
/// cannot do); 401 without a token.
async fn session(State(state): State<AppState>, headers: HeaderMap) -> Response {
    match auth::role(&headers, &state) {
        Some(role) => axum::Json(serde_json::json!({ "role": role.name() })).into_response(),
        None => ApiError::unauthorized().into_response(),
    }
}

/// Unknown `/api` paths: 401 without the token (axum does not run route
/// layers for a nested fallback), 404 with it.
async fn api_not_found(State(state): State<AppState>, headers: HeaderMap, uri: Uri) -> ApiError {
    if auth::role(&headers, &state).is_none() {
        return ApiError::unauthorized();
    }
    ApiError::not_found(format!("no API route {}", uri.path()))
}

/// `/`: with a valid `?token=`, set the cookie and drop the token from the
/// address bar; otherwise serve the console (which asks for the token).
async fn index(
    State(state): State<AppState>,
    Query(q): Query<HashMap<String, String>>,
) -> Response {
    if let Some(token) = q.get("token") {
        if auth::role_of_token(token, &state).is_some() {
            let mut r = Redirect::to("/").into_response();
            if let Ok(v) = auth::cookie(token, state.tls).parse() {
                r.headers_mut().insert(header::SET_COOKIE, v);
            }
            return r;
        }
        // A wrong token gets the page, which asks for the right one.
        let mut page = serve_web(&state, "index.html").await;
        *page.status_mut() = StatusCode::UNAUTHORIZED;
        return page;
    }
    serve_web(&state, "index.html").await
}

async fn static_file(State(state): State<AppState>, uri: Uri) -> Response {
    let path = uri.path().trim_start_matches('/');
    serve_web(&state, path).await
}

fn mime(path: &str) -> &'static str {
    match path.rsplit('.').next() {
        Some("html") => "text/html; charset=utf-8",
        Some("js" | "mjs") => "text/javascript; charset=utf-8",
        Some("css") => "text/css; charset=utf-8",
        Some("svg") => "image/svg+xml",
        Some("png") => "image/png",
        Some("jpg" | "jpeg") => "image/jpeg",
        Some("json") => "application/json",
        Some("txt" | "md") => "text/plain; charset=utf-8",
        _ => "application/octet-stream",
    }
}

async fn serve_web(state: &AppState, path: &str) -> Response {
    // Only plain relative paths: no "..", no absolute, no backslashes.
    if path.split('/').any(|p| p == ".." || p.contains('\\')) || path.starts_with('/') {
        return (StatusCode::BAD_REQUEST, "bad path").into_response();
    }
    let bytes: Option<Vec<u8>> = match &state.web_dir {
        Some(dir) => tokio::fs::read(dir.join(path)).await.ok(),
        None => WEB.get_file(path).map(|f| f.contents().to_vec()),
    };
    match bytes {
        Some(b) => (
            [
                (header::CONTENT_TYPE, mime(path)),
                (header::CACHE_CONTROL, "no-cache"),
            ],
            b,
        )
            .into_response(),
        None => (StatusCode::NOT_FOUND, "not found").into_response(),
    }
}
