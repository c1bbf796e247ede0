//! The router: `/api` (token-protected but for health), the console's
//! static files (embedded in the binary, or read from `--web-dir` while
//! developing), and the `/?token=` exchange for the console's cookie.

use crate::api::{self, auth, error::ApiError};
use crate::camera::CameraFeed;
use crate::live::Live;
use axum::extract::{DefaultBodyLimit, Query, State};
use axum::http::{header, HeaderMap, StatusCode, Uri};
use axum::response::{IntoResponse, Redirect, Response};
use axum::routing::{get, post};
use axum::Router;
use include_dir::{include_dir, Dir};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

/// The console, built into the binary so the rover runs one file.
static WEB: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/../web");

/// Bodies larger than this are refused with 413.
pub const MAX_BODY: usize = 1 << 20;

#[derive(Debug, Clone)]
pub struct AppState {
    pub token: Arc<str>,
    pub live: Live,
    /// The latest telemetry as JSON, serialised once for all viewers.
    pub telemetry_json: tokio::sync::watch::Receiver<Arc<str>>,
    pub runs_dir: PathBuf,
    pub maps_dir: PathBuf,
    /// Serve the console from this folder instead of the embedded copy.
    pub web_dir: Option<PathBuf>,
    /// Calibration profiles (`<name>.toml`).
    pub calibration_dir: PathBuf,
    /// Camera frames, encoded once for every client.
    pub camera: CameraFeed,
}

impl AppState {
    /// Must be called inside a tokio runtime (it starts the telemetry
    /// serialiser and the frame encoder). Profiles go to `calibration/`
    /// unless `with_calibration_dir` says otherwise.
    pub fn new(
        token: &str,
        live: Live,
        runs_dir: PathBuf,
        maps_dir: PathBuf,
        web_dir: Option<PathBuf>,
    ) -> Self {
        let telemetry_json = crate::live::spawn_telemetry_json(&live);
        let camera = CameraFeed::spawn(live.frames.clone(), live.frame_demand.clone());
        Self {
            token: token.into(),
            live,
            telemetry_json,
            runs_dir,
            maps_dir,
            web_dir,
            calibration_dir: PathBuf::from("calibration"),
            camera,
        }
    }

    pub fn with_calibration_dir(mut self, dir: PathBuf) -> Self {
        self.calibration_dir = dir;
        self
    }
}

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
    let api = protected.route("/health", get(api::telemetry::health));
    Router::new()
        .nest("/api", api)
        .route("/", get(index))
        .fallback(static_file)
        .layer(DefaultBodyLimit::max(MAX_BODY))
        .with_state(state)
}

/// Unknown `/api` paths: 401 without the token (axum does not run route
/// layers for a nested fallback), 404 with it.
async fn api_not_found(State(state): State<AppState>, headers: HeaderMap, uri: Uri) -> ApiError {
    if !auth::authorized(&headers, &state.token) {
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
        if auth::same(token, &state.token) {
            let mut r = Redirect::to("/").into_response();
            if let Ok(v) = auth::cookie(&state.token).parse() {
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
