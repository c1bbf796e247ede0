//! `GET /api/maps` (the map files under the maps folder, with their name,
//! version, cell size and blocked-cell count) and `GET /api/maps/{name}`
//! (one map file as stored).

use super::error::ApiError;
use super::names::check_name;
use super::state::AppState;
use axum::extract::{Path, State};
use axum::Json;
use rover::planner::Map;
use serde_json::{json, Value};

pub async fn list(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    // Loading every map checks every grid: map work, off the async workers.
    let dir = state.maps_dir.clone();
    state.heavy.run(move || list_in(&dir)).await?.map(Json)
}

fn list_in(dir: &std::path::Path) -> Result<Value, ApiError> {
    let mut maps = Vec::new();
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(json!({ "maps": [] })),
        Err(e) => return Err(ApiError::internal(format!("maps folder: {e}"))),
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let Some(name) = path.file_stem().and_then(|s| s.to_str()).map(String::from) else {
            continue;
        };
        if path.extension().and_then(|e| e.to_str()) != Some("json")
            || check_name("map", &name).is_err()
        {
            continue;
        }
        maps.push(match Map::load(&path) {
            Ok(m) => json!({
                "name": name,
                "version": m.version,
                "cell_m": m.cell_m,
                "width": m.grid.width(),
                "height": m.grid.height(),
                "blocked_cells": m.grid.blocked_count(),
                "zones": m.zones.len(),
                "valid": true,
            }),
            Err(e) => json!({ "name": name, "valid": false, "error": e.to_string() }),
        });
    }
    maps.sort_by(|a, b| a["name"].as_str().cmp(&b["name"].as_str()));
    Ok(json!({ "maps": maps }))
}

pub async fn get(
    State(state): State<AppState>,
    Path(name): Path<String>,
) -> Result<Json<Value>, ApiError> {
    check_name("map", &name)?;
    let path = state.maps_dir.join(format!("{name}.json"));
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(ApiError::not_found(format!("no map {name:?}")))
        }
        Err(e) => return Err(ApiError::internal(format!("map {name}: {e}"))),
    };
    serde_json::from_str(&text)
        .map(Json)
        .map_err(|e| ApiError::internal(format!("map {name} is not valid JSON: {e}")))
}
