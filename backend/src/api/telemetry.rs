//! `GET /api/health`, `GET /api/telemetry` (the latest snapshot) and
//! `GET /api/config` (devices found and self-configuration decisions).

use super::error::ApiError;
use super::state::AppState;
use axum::extract::State;
use axum::Json;
use serde_json::{json, Value};

pub async fn health() -> Json<Value> {
    Json(json!({ "status": "ok", "version": env!("CARGO_PKG_VERSION") }))
}

pub async fn telemetry(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    let t = state.live.telemetry.borrow().clone();
    serde_json::to_value(&*t)
        .map(Json)
        .map_err(|e| ApiError::internal(format!("telemetry: {e}")))
}

pub async fn config(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    let run = state.live.run.borrow().clone();
    let Some(config) = run.config else {
        return Err(ApiError::conflict(match run.error {
            Some(e) => format!("the mission did not start: {e}"),
            None => "the mission is still starting".into(),
        }));
    };
    serde_json::to_value(&*config)
        .map(Json)
        .map_err(|e| ApiError::internal(format!("config: {e}")))
}
