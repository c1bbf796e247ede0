//! The A* Map Tool's API: preview the blocked cells of zones drawn in the
//! browser, save and delete map files, plan on a map, make a map the one
//! the running controller uses, and import/export GeoJSON and `.plan`.
//! Every cell the browser previews comes from the same Rust rasteriser that
//! writes the file, so the preview is exactly what the planner will see.

use super::error::{body_bytes, parse_json, ApiError};
use super::names::check_name;
use super::state::AppState;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, Query, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use base64::Engine as _;
use rover::geo::LatLon;
use rover::mission::MissionCommand;
use rover::planner::{self, check_zones, interchange, limits, Bounds, Map, RouteError, Zone};
use serde::Deserialize;
use serde_json::{json, Value};
use std::collections::HashMap;
use std::sync::Arc;

/// The Map Tool's map: zones as GeoJSON, the bounds rectangle, the cell size.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapBody {
    #[serde(default)]
    pub title: Option<String>,
    pub zones: Value,
    pub bounds: Bounds,
    pub cell_m: f64,
}

/// A 422 with one entry per offending zone.
/// `field` is the JSON path of the first problem's value, or `zones`.
fn zone_errors(problems: Vec<planner::ZoneProblem>, field: &str) -> Response {
    let first = problems
        .first()
        .map(|p| format!("zone {:?}: {}", p.name, p.message))
        .unwrap_or_default();
    let body = json!({
        "error": { "code": "invalid", "message": first, "field": field },
        "zones": problems,
    });
    (StatusCode::UNPROCESSABLE_ENTITY, Json(body)).into_response()
}

/// Parses a Map Tool body, validates and rasterises it: what preview and
/// save run (and the fuzzers, through `crate::untrusted`).
pub(crate) fn build_body(name: &str, bytes: &[u8]) -> Result<(Map, Vec<String>), Response> {
    let body: MapBody = parse_json(bytes).map_err(IntoResponse::into_response)?;
    build(name, &body)
}

/// Validates and rasterises: every zone checked, all problems reported.
fn build(name: &str, body: &MapBody) -> Result<(Map, Vec<String>), Response> {
    let features = body
        .zones
        .get("features")
        .and_then(Value::as_array)
        .ok_or_else(|| {
            ApiError::invalid("zones", "must be a GeoJSON FeatureCollection").into_response()
        })?;
    if features.len() > limits::MAX_ZONES {
        return Err(ApiError::invalid(
            "zones",
            format!(
                "{} zones is more than the {} allowed per map",
                features.len(),
                limits::MAX_ZONES
            ),
        )
        .into_response());
    }
    let mut zones: Vec<Zone> = Vec::new();
    let mut problems = Vec::new();
    for (index, f) in features.iter().enumerate() {
        match Zone::from_feature(f, &format!("zones[{index}]")) {
            Ok(z) => zones.push(z),
            Err((field, message)) => {
                let name = f["properties"]["name"].as_str().unwrap_or("").to_string();
                problems.push(planner::ZoneProblem {
                    index,
                    name,
                    message: format!("{field}: {message}"),
                });
            }
        }
    }
    if !problems.is_empty() {
        return Err(zone_errors(problems, "zones"));
    }
    // A bad name belongs to its zone's row in the Map Tool, like any other
    // problem of one zone (the limits below would name only the first).
    let named: Vec<planner::ZoneProblem> = zones
        .iter()
        .enumerate()
        .filter_map(|(index, z)| {
            limits::check_zone_name(&z.name)
                .err()
                .map(|message| planner::ZoneProblem {
                    index,
                    name: z.name.clone(),
                    message,
                })
        })
        .collect();
    if let Some(first) = named.first() {
        let field = format!("zones[{}].name", first.index);
        return Err(zone_errors(named, &field));
    }
    // Before the pairwise checks: they are quadratic in the vertices.
    limits::check_zone_limits(&zones)
        .map_err(|e| ApiError::invalid(&e.field, e.message).into_response())?;
    let (problems, warnings) = check_zones(&zones, &body.bounds);
    if !problems.is_empty() {
        return Err(zone_errors(problems, "zones"));
    }
    let title = body.title.clone().unwrap_or_else(|| name.to_string());
    let map = Map::build(&title, zones, body.bounds, body.cell_m).map_err(|e| {
        let field = e.field().unwrap_or("map").to_string();
        ApiError::invalid(&field, e.to_string()).into_response()
    })?;
    Ok((map, warnings))
}

fn summary(map: &Map, warnings: &[String]) -> Value {
    json!({
        "width": map.grid.width(),
        "height": map.grid.height(),
        "cell_m": map.cell_m,
        "utm_zone": map.zone.number,
        "utm_letter": map.zone.letter.to_string(),
        "origin": { "easting": map.origin.x, "northing": map.origin.y },
        "blocked": base64::engine::general_purpose::STANDARD.encode(map.grid.to_bytes()),
        "blocked_cells": map.grid.blocked_count(),
        "total_cells": map.grid.len(),
        "version": map.version,
        "warnings": warnings,
    })
}

pub async fn preview(
    State(state): State<AppState>,
    body: Result<Bytes, BytesRejection>,
) -> Response {
    let bytes = match body_bytes(body) {
        Ok(b) => b,
        Err(e) => return e.into_response(),
    };
    let work = state
        .heavy
        .run(move || build_body("preview", &bytes).map(|(map, warnings)| summary(&map, &warnings)));
    match work.await {
        Ok(Ok(v)) => Json(v).into_response(),
        Ok(Err(r)) => r,
        Err(e) => e.into_response(),
    }
}

pub async fn put(
    State(state): State<AppState>,
    Path(name): Path<String>,
    Query(q): Query<HashMap<String, String>>,
    body: Result<Bytes, BytesRejection>,
) -> Response {
    if let Err(e) = check_name("map", &name) {
        return e.into_response();
    }
    let bytes = match body_bytes(body) {
        Ok(b) => b,
        Err(e) => return e.into_response(),
    };
    let overwrite = q.get("overwrite").is_some_and(|v| v == "true");
    let dir = state.maps_dir.clone();
    match state
        .heavy
        .run(move || save(&dir, &name, &bytes, overwrite))
        .await
    {
        Ok(r) => r,
        Err(e) => e.into_response(),
    }
}

/// Parses, checks, rasterises and writes one map (on the map-work pool).
fn save(dir: &std::path::Path, name: &str, bytes: &[u8], overwrite: bool) -> Response {
    let (mut map, warnings) = match build_body(name, bytes) {
        Ok(v) => v,
        Err(r) => return r,
    };
    let path = dir.join(format!("{name}.json"));
    let existing = Map::load(&path).ok();
    let existed = path.exists();
    if existed && !overwrite {
        return ApiError::conflict(format!(
            "map {name:?} exists; PUT with ?overwrite=true to replace it"
        ))
        .into_response();
    }
    // Versions only go up, so the controller and the console can tell a re-save.
    map.version = existing.map_or(1, |m| m.version + 1);
    if let Err(e) = write_atomically(dir, name, &map.to_json()) {
        return ApiError::internal(format!("writing map {name}: {e}")).into_response();
    }
    let status = if existed {
        StatusCode::OK
    } else {
        StatusCode::CREATED
    };
    let mut out = summary(&map, &warnings);
    out["name"] = json!(name);
    (status, Json(out)).into_response()
}

/// A reader sees the old file or the new one, never half of one.
fn write_atomically(dir: &std::path::Path, name: &str, text: &str) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    rover::atomic_write::write_atomic(&dir.join(format!("{name}.json")), text.as_bytes())
}

pub async fn delete(
    State(state): State<AppState>,
    Path(name): Path<String>,
) -> Result<StatusCode, ApiError> {
    check_name("map", &name)?;
    let path = state.maps_dir.join(format!("{name}.json"));
    match std::fs::remove_file(&path) {
        Ok(()) => Ok(StatusCode::NO_CONTENT),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            Err(ApiError::not_found(format!("no map {name:?}")))
        }
        Err(e) => Err(ApiError::internal(format!("deleting map {name}: {e}"))),
    }
}

fn load(dir: &std::path::Path, name: &str) -> Result<Map, ApiError> {
    check_name("map", name)?;
    let path = dir.join(format!("{name}.json"));
    if !path.is_file() {
        return Err(ApiError::not_found(format!("no map {name:?}")));
    }
    Map::load(&path).map_err(|e| ApiError::invalid("map", e.to_string()))
}

/// Loads a map on the map-work pool (reading and checking a big grid is
/// not free).
async fn load_off_loop(state: &AppState, name: &str) -> Result<Map, ApiError> {
    let (dir, name) = (state.maps_dir.clone(), name.to_string());
    state.heavy.run(move || load(&dir, &name)).await?
}

/// Plan on a saved map (`map`) or on the Map Tool's unsaved drawing
/// (`draft`, the body /api/maps/preview takes): exactly one of them.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanBody {
    #[serde(default)]
    map: Option<String>,
    #[serde(default)]
    draft: Option<MapBody>,
    from: [f64; 2],
    to: [f64; 2],
}

/// Budget for planning from the Map Tool, in the search's work units (jump
/// points expanded plus 64-cell words scanned, `planner::jps`).
const TOOL_BUDGET_NODES: usize = 4_000_000;

pub async fn plan(State(state): State<AppState>, body: Result<Bytes, BytesRejection>) -> Response {
    let bytes = match body_bytes(body) {
        Ok(b) => b,
        Err(e) => return e.into_response(),
    };
    let dir = state.maps_dir.clone();
    // Rasterising a drawing and an A* search of up to TOOL_BUDGET_NODES are
    // heavy: on the map-work pool, off the workers that carry the E-STOP.
    match state.heavy.run(move || plan_request(&dir, &bytes)).await {
        Ok(Ok(v)) => Json(v).into_response(),
        Ok(Err(r)) => r,
        Err(e) => e.into_response(),
    }
}

/// Reads the request, finds the map (saved or drawn) and plans on it (on
/// the map-work pool).
fn plan_request(dir: &std::path::Path, bytes: &[u8]) -> Result<Value, Response> {
    let body: PlanBody = parse_json(bytes).map_err(IntoResponse::into_response)?;
    let map = match (&body.map, &body.draft) {
        (Some(name), None) => load(dir, name).map_err(IntoResponse::into_response)?,
        (None, Some(draft)) => build("draft", draft)?.0,
        _ => {
            return Err(ApiError::invalid(
                "map",
                "give either map (a saved map's name) or draft (zones, bounds, cell_m)",
            )
            .into_response())
        }
    };
    plan_on(&map, &body).map_err(IntoResponse::into_response)
}

fn plan_on(map: &Map, body: &PlanBody) -> Result<Value, ApiError> {
    let point = |field: &str, p: [f64; 2]| {
        let ll = LatLon::new(p[0], p[1]);
        ll.validate()
            .and_then(|_| map.zone.to_point(ll))
            .map_err(|e| ApiError::invalid(field, e.to_string()))
    };
    let (from, to) = (point("from", body.from)?, point("to", body.to)?);
    let ll = |p: rover::geo::Point| map.zone.to_lat_lon(p).ok().map(|l| [l.lat, l.lon]);
    match planner::plan(map, from, to, TOOL_BUDGET_NODES) {
        Ok(route) => Ok(json!({
            "waypoints": route.waypoints.iter().filter_map(|p| ll(*p)).collect::<Vec<_>>(),
            "length_m": route.cost_m,
            "grid_length_m": route.grid_cost_m,
            "start_moved": route.start_moved.and_then(|c| ll(map.cell_center(c))),
            "goal_moved": route.goal_moved.and_then(|c| ll(map.cell_center(c))),
            "expanded": route.expanded,
        })),
        Err(e) => {
            let (code, field) = match e {
                RouteError::StartOffMap(_) => ("start_off_map", "from"),
                RouteError::GoalOffMap(_) => ("goal_off_map", "to"),
                RouteError::NoPath { .. } | RouteError::NoFreeCell => ("no_path", "to"),
                RouteError::BudgetExhausted { .. } => ("budget_exhausted", "map"),
            };
            Err(
                ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, code, e.to_string())
                    .with_field(field),
            )
        }
    }
}

pub async fn activate(
    State(state): State<AppState>,
    Path(name): Path<String>,
) -> Result<(StatusCode, Json<Value>), ApiError> {
    let map = load_off_loop(&state, &name).await?;
    let version = map.version;
    let outside = off_map(&map, &state.live.telemetry.borrow());
    if !outside.is_empty() {
        return Err(ApiError::conflict(format!(
            "map {name:?} does not contain {}: the rover would plan off it and drive straight",
            outside.join(" or ")
        ))
        .with_field(outside.join(",")));
    }
    if !state
        .live
        .command(MissionCommand::SetMap(Arc::new(map), name.clone()))
    {
        return Err(ApiError::conflict("no mission is running to take the map"));
    }
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({ "activated": name, "version": version })),
    ))
}

/// What the mission needs on a map that the map lacks: the rover's
/// position and the flag, as telemetry last reported them (an unknown one
/// cannot be checked and does not refuse the map).
fn off_map(map: &Map, t: &rover::controller::telemetry::Telemetry) -> Vec<&'static str> {
    let on_map = |lat: f64, lon: f64| {
        map.to_point(LatLon::new(lat, lon))
            .ok()
            .and_then(|p| map.cell_of(p))
            .is_some()
    };
    let mut out = Vec::new();
    if let Some(r) = &t.rover {
        if !on_map(r.lat, r.lon) {
            out.push("rover");
        }
    }
    if let Some([lat, lon]) = t.flag {
        if !on_map(lat, lon) {
            out.push("flag");
        }
    }
    out
}

pub async fn import(
    State(state): State<AppState>,
    Query(q): Query<HashMap<String, String>>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<Value>, ApiError> {
    let bytes = body.map_err(|e| {
        if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "too_large",
                "the file is larger than 1 MiB",
            )
        } else {
            ApiError::bad_request(e.body_text())
        }
    })?;
    state
        .heavy
        .run(move || import_file(q.get("format").map(String::as_str), &bytes))
        .await?
        .map(Json)
}

/// Reads an imported file into the Map Tool's zones (on the map-work pool).
pub(crate) fn import_file(format: Option<&str>, bytes: &[u8]) -> Result<Value, ApiError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|_| ApiError::bad_request("the file is not UTF-8 text"))?;
    let format = format.unwrap_or_else(|| {
        if text.contains("\"fileType\"") {
            "plan"
        } else {
            "geojson"
        }
    });
    let imported = match format {
        "geojson" => interchange::import_geojson(text),
        "plan" => interchange::import_plan(text),
        other => {
            return Err(
                ApiError::bad_request(format!("format {other:?}: use geojson or plan"))
                    .with_field("format"),
            )
        }
    }
    .map_err(|m| {
        ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid", m).with_field("file")
    })?;
    Ok(json!({
        "zones": planner::map_file::zones_to_geojson(&imported.zones),
        "bounds": imported.bounds,
        "warnings": imported.warnings,
    }))
}

pub async fn export(
    State(state): State<AppState>,
    Path(name): Path<String>,
    Query(q): Query<HashMap<String, String>>,
) -> Result<Response, ApiError> {
    let map = load_off_loop(&state, &name).await?;
    let format = q.get("format").map(String::as_str).unwrap_or("geojson");
    // ?dry_run=true: what the format cannot keep, for the user to accept
    // before downloading (GeoJSON keeps everything of ours).
    if q.get("dry_run").is_some_and(|v| v == "true") {
        let losses = match format {
            "geojson" => Vec::new(),
            "plan" => interchange::plan_losses(&map),
            other => {
                return Err(
                    ApiError::bad_request(format!("format {other:?}: use geojson or plan"))
                        .with_field("format"),
                )
            }
        };
        return Ok(Json(json!({ "format": format, "losses": losses })).into_response());
    }
    let (body, ext) = match format {
        "geojson" => (interchange::export_geojson(&map), "geojson"),
        "plan" => (interchange::export_plan(&map).0, "plan"),
        other => {
            return Err(
                ApiError::bad_request(format!("format {other:?}: use geojson or plan"))
                    .with_field("format"),
            )
        }
    };
    let disposition = format!("attachment; filename=\"{name}.{ext}\"");
    Ok((
        [
            (header::CONTENT_TYPE, "application/json".to_string()),
            (header::CONTENT_DISPOSITION, disposition),
        ],
        body.to_string(),
    )
        .into_response())
}
