//! `/api/imagery`: the offline imagery (see `crate::imagery`). The list, a
//! single image as a lat/lon-aligned PNG with its bounds in the list,
//! MBTiles tiles by XYZ, and uploads into `<data-dir>/imagery` (the
//! operator's token only, like every change; size-limited). File and pixel
//! work runs on a pool of its own like the map work's (`heavy.rs`), never on the workers that
//! carry telemetry and the E-STOP.

use super::error::ApiError;
use super::state::AppState;
use crate::imagery::{Problem, MAX_UPLOAD};
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, Query, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::json;
use std::collections::HashMap;

impl From<Problem> for ApiError {
    fn from(p: Problem) -> Self {
        match p {
            Problem::NotFound(m) => ApiError::not_found(m),
            Problem::Unusable(m) => ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "unusable", m),
            Problem::Bad(m) => ApiError::bad_request(m),
            Problem::Exists(m) => ApiError::conflict(m),
            Problem::Io(m) => ApiError::internal(m),
        }
    }
}

/// File and pixel work on the imagery pool (a bounded, low-priority
/// `heavy.rs` pool with a time budget, apart from the map work), never on
/// the workers that carry telemetry and the E-STOP.
async fn blocking<T: Send + 'static>(
    state: &AppState,
    f: impl FnOnce() -> Result<T, Problem> + Send + 'static,
) -> Result<T, ApiError> {
    state.imagery_pool.run(f).await?.map_err(ApiError::from)
}

pub async fn list(State(state): State<AppState>) -> Result<Json<serde_json::Value>, ApiError> {
    let catalog = state.imagery.clone();
    let entries = blocking(&state, move || Ok(catalog.list())).await?;
    Ok(Json(json!({ "imagery": entries })))
}

pub async fn image(
    State(state): State<AppState>,
    Path(name): Path<String>,
) -> Result<Response, ApiError> {
    let catalog = state.imagery.clone();
    let png = blocking(&state, move || catalog.image_png(&name)).await?;
    Ok((
        [
            (header::CONTENT_TYPE, "image/png"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        png.as_ref().clone(),
    )
        .into_response())
}

pub async fn tile(
    State(state): State<AppState>,
    Path((name, z, x, y)): Path<(String, u8, u32, String)>,
) -> Result<Response, ApiError> {
    // The y may carry the format's extension (Leaflet URL templates).
    let y: u32 = y
        .split('.')
        .next()
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| {
            ApiError::bad_request(format!("tile row {y:?} is not a number")).with_field("y")
        })?;
    let catalog = state.imagery.clone();
    let (bytes, format) = blocking(&state, move || catalog.tile(&name, z, x, y)).await?;
    let mime = match format.as_str() {
        "jpg" => "image/jpeg",
        "webp" => "image/webp",
        _ => "image/png",
    };
    Ok(([(header::CONTENT_TYPE, mime)], bytes).into_response())
}

pub async fn upload(
    State(state): State<AppState>,
    Path(name): Path<String>,
    Query(q): Query<HashMap<String, String>>,
    body: Result<Bytes, BytesRejection>,
) -> Result<(StatusCode, Json<serde_json::Value>), ApiError> {
    let bytes = body.map_err(|e| {
        if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "too_large",
                format!("imagery uploads are limited to {} MiB", MAX_UPLOAD >> 20),
            )
        } else {
            ApiError::bad_request(e.body_text())
        }
    })?;
    if bytes.is_empty() {
        return Err(ApiError::bad_request("the upload is empty"));
    }
    let overwrite = q.get("overwrite").is_some_and(|v| v == "true");
    let catalog = state.imagery.clone();
    let stored = name.clone();
    let entry = blocking(&state, move || catalog.store(&stored, &bytes, overwrite)).await?;
    Ok((
        StatusCode::CREATED,
        Json(json!({ "stored": name, "entry": entry })),
    ))
}
