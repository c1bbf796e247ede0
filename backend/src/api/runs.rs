//! The runs folder over HTTP: `GET /api/runs` (every run, newest first,
//! with its summary fields), `GET /api/runs/{id}/{file}` for the run's
//! files and the exports made from its record (`run.mcap`, `log.jsonl`,
//! `summary.json`, `track.gpx`, `track.kml`, `telemetry.csv`), all with
//! HTTP Range (a download that broke off over a flaky field link resumes)
//! and `Content-Disposition`; `GET /api/runs/{id}/telemetry` for a window
//! of the recorded telemetry; `DELETE /api/runs/{id}`.
//!
//! Reading a record and making an export is heavy: it runs on the blocking
//! pool, at most `HEAVY_AT_ONCE` at a time, never on the async workers that
//! carry the E-STOP and telemetry.

use super::error::ApiError;
use super::names::check_name;
use super::state::AppState;
use axum::body::Body;
use axum::extract::{Path, Query, Request, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use rover::record::reader::RunRecord;
use rover::record::{export, topics};
use serde::Deserialize;
use serde_json::{json, Value};
use std::path::PathBuf;
use tokio::sync::Semaphore;
use tower::ServiceExt;
use tower_http::services::ServeFile;

/// Record reads and exports running at once; more wait their turn.
const HEAVY_AT_ONCE: usize = 2;
static HEAVY: Semaphore = Semaphore::const_new(HEAVY_AT_ONCE);

/// Most telemetry snapshots one window request returns.
pub const WINDOW_LIMIT: usize = 5000;

/// The first bytes of a record hold its `comeback.run` metadata.
const HEAD_BYTES: usize = 1 << 20;

/// Runs a heavy job on the blocking pool, bounded by `HEAVY`.
pub(super) async fn heavy<T: Send + 'static>(
    job: impl FnOnce() -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    let _permit = HEAVY
        .acquire()
        .await
        .map_err(|_| ApiError::internal("the export queue is closed"))?;
    tokio::task::spawn_blocking(job)
        .await
        .map_err(|e| ApiError::internal(format!("export task: {e}")))?
}

/// The run's metadata from the head of its record, if it has one.
fn mission_head(dir: &std::path::Path) -> Option<rover::record::MissionRecord> {
    use std::io::Read;
    let mut head = Vec::with_capacity(64 * 1024);
    std::fs::File::open(dir.join("run.mcap"))
        .ok()?
        .take(HEAD_BYTES as u64)
        .read_to_end(&mut head)
        .ok()?;
    RunRecord::from_bytes(&head, Some(&[])).ok()?.mission
}

fn folder_size(dir: &std::path::Path) -> u64 {
    std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .flatten()
                .filter_map(|e| e.metadata().ok())
                .filter(|m| m.is_file())
                .map(|m| m.len())
                .sum()
        })
        .unwrap_or(0)
}

fn list_runs(runs_dir: PathBuf, current: Option<String>) -> Result<Value, ApiError> {
    let mut runs = Vec::new();
    let entries = match std::fs::read_dir(&runs_dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(json!({ "runs": [] })),
        Err(e) => return Err(ApiError::internal(format!("runs folder: {e}"))),
    };
    for entry in entries.flatten() {
        let Some(id) = entry.file_name().to_str().map(String::from) else {
            continue;
        };
        let dir = entry.path();
        if check_name("run", &id).is_err() || !dir.join("log.jsonl").is_file() {
            continue;
        }
        let log = dir.join("log.jsonl");
        let meta = std::fs::metadata(&log).ok();
        let modified = meta.as_ref().and_then(|m| m.modified().ok());
        let summary: Option<Value> = std::fs::read_to_string(dir.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        let mission = mission_head(&dir);
        let s = summary.as_ref();
        let field = |k: &str| s.map_or(Value::Null, |s| s[k].clone());
        let started = mission.as_ref().map(|m| {
            let t = std::time::UNIX_EPOCH + std::time::Duration::from_nanos(m.start_unix_ns);
            humantime::format_rfc3339_seconds(t).to_string()
        });
        runs.push((
            modified,
            json!({
                "id": id,
                "live": current.as_deref() == Some(id.as_str()) && summary.is_none(),
                // This server's own run, going on or just ended: what a
                // console reloaded after the end catches up with.
                "current": current.as_deref() == Some(id.as_str()),
                "outcome": field("outcome"),
                "reason": field("reason"),
                "started": started,
                "mission_time_s": field("mission_time_s"),
                "wall_time_s": field("wall_time_s"),
                "distance_travelled_m": field("distance_travelled_m"),
                "stop_distance_to_flag_m": field("stop_distance_to_flag_m"),
                "config": mission.as_ref().map(|m| m.config_name.clone()),
                "scenario": mission.as_ref().map(|m| m.label.clone()),
                "kind": mission.as_ref().map(|m| m.kind.clone()),
                "seed": mission.as_ref().map(|m| m.seed).or_else(|| s.and_then(|s| s["seed"].as_u64())),
                // Ticks a mission second: with it a client asks the
                // telemetry window for a bounded number of snapshots
                // (`every`) before the run has a summary.
                "tick_hz": mission.as_ref().map(|m| m.tick_hz),
                "size_bytes": folder_size(&dir),
                "has_record": dir.join("run.mcap").is_file(),
                "log_bytes": meta.map(|m| m.len()),
                "modified": modified.map(|m| humantime::format_rfc3339_seconds(m).to_string()),
                "summary": summary,
            }),
        ));
    }
    runs.sort_by_key(|r| std::cmp::Reverse(r.0));
    Ok(json!({ "runs": runs.into_iter().map(|r| r.1).collect::<Vec<_>>() }))
}

pub async fn list(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    let current = state.live.run.borrow().id.clone();
    let runs_dir = state.runs_dir.clone();
    heavy(move || list_runs(runs_dir, current)).await.map(Json)
}

/// The run's folder, after checking the name; 404 when there is none.
pub(super) fn run_dir(state: &AppState, id: &str) -> Result<PathBuf, ApiError> {
    check_name("run", id)?;
    let dir = state.runs_dir.join(id);
    if !dir.join("log.jsonl").is_file() {
        return Err(ApiError::not_found(format!("no run {id:?}")));
    }
    Ok(dir)
}

pub(super) fn is_live(state: &AppState, id: &str) -> bool {
    let run = state.live.run.borrow();
    run.id.as_deref() == Some(id) && run.summary.is_none()
}

async fn serve_file(
    path: PathBuf,
    mime: &str,
    filename: String,
    req: Request,
) -> Result<Response, ApiError> {
    // RFC 9110 14.2: a server may ignore Range. One satisfiable range is
    // served as 206; anything else (several ranges, none satisfiable,
    // nonsense) gets the whole file with 200 rather than a 416.
    let mut req = req;
    let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    let range = req
        .headers()
        .get(header::RANGE)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| single_satisfiable_range(v, len))
        .and_then(|r| header::HeaderValue::from_str(&r).ok());
    match range {
        Some(r) => {
            req.headers_mut().insert(header::RANGE, r);
        }
        None => {
            req.headers_mut().remove(header::RANGE);
        }
    }
    let mut response = ServeFile::new_with_mime(
        &path,
        &mime.parse().map_err(|_| ApiError::internal("mime type"))?,
    )
    .oneshot(req)
    .await
    .map_err(|e| ApiError::internal(format!("reading {}: {e}", path.display())))?
    .map(Body::new)
    .into_response();
    if let Ok(v) = format!("attachment; filename=\"{filename}\"").parse() {
        response
            .headers_mut()
            .insert(header::CONTENT_DISPOSITION, v);
    }
    Ok(response)
}

/// Makes `name` from the record into the run folder (once for a finished
/// run; afresh while the run goes on, as its record grows).
fn make_export(dir: PathBuf, name: &'static str, live: bool) -> Result<PathBuf, ApiError> {
    let out = dir.join(name);
    let record_path = dir.join("run.mcap");
    let modified = |p: &std::path::Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    if !live && out.is_file() && modified(&out) >= modified(&record_path) {
        return Ok(out);
    }
    if !record_path.is_file() {
        return Err(ApiError::not_found(format!(
            "{}: this run has no record (run.mcap)",
            dir.display()
        )));
    }
    let keep: &[&str] = &[topics::TELEMETRY, topics::INPUT, topics::OUTPUT];
    let record = RunRecord::open(&record_path, Some(keep))
        .map_err(|e| ApiError::conflict(format!("the record cannot be read: {e}")))?;
    let text = match name {
        "track.gpx" => export::gpx(&record),
        "track.kml" => export::kml(&record),
        _ => export::csv(&record),
    };
    let tmp = dir.join(format!(".{name}.tmp"));
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, &out))
        .map_err(|e| ApiError::internal(format!("writing {}: {e}", out.display())))?;
    Ok(out)
}

pub async fn file(
    State(state): State<AppState>,
    Path((id, name)): Path<(String, String)>,
    req: Request,
) -> Result<Response, ApiError> {
    let dir = run_dir(&state, &id)?;
    let (mime, export): (&str, Option<&'static str>) = match name.as_str() {
        "log.jsonl" => ("application/x-ndjson", None),
        "summary.json" => ("application/json", None),
        "run.mcap" => ("application/octet-stream", None),
        "track.gpx" => ("application/gpx+xml", Some("track.gpx")),
        "track.kml" => ("application/vnd.google-earth.kml+xml", Some("track.kml")),
        "telemetry.csv" => ("text/csv; charset=utf-8", Some("telemetry.csv")),
        other => {
            return Err(ApiError::not_found(format!(
                "run {id:?} has no file {other:?} (log.jsonl, summary.json, run.mcap, track.gpx, track.kml, telemetry.csv)"
            )))
        }
    };
    let path = match export {
        Some(export) => {
            let live = is_live(&state, &id);
            heavy(move || make_export(dir, export, live)).await?
        }
        None => dir.join(&name),
    };
    if !path.is_file() {
        return Err(ApiError::not_found(format!("run {id:?} has no {name} yet")));
    }
    serve_file(path, mime, format!("{id}.{name}"), req).await
}

/// The old route, kept: `GET /api/runs/{id}/log.jsonl`.
pub async fn log(
    state: State<AppState>,
    Path(id): Path<String>,
    req: Request,
) -> Result<Response, ApiError> {
    file(state, Path((id, "log.jsonl".to_string())), req).await
}

#[derive(Debug, Deserialize)]
pub struct WindowQuery {
    pub from: Option<f64>,
    pub to: Option<f64>,
    pub every: Option<usize>,
}

/// `GET /api/runs/{id}/telemetry?from=&to=&every=`: the recorded snapshots
/// between mission seconds `from` and `to`, every `every`-th one, at most
/// `WINDOW_LIMIT`; `next_from` says where to continue when cut.
pub async fn telemetry(
    State(state): State<AppState>,
    Path(id): Path<String>,
    Query(q): Query<WindowQuery>,
) -> Result<Json<Value>, ApiError> {
    let dir = run_dir(&state, &id)?;
    let from = q.from.unwrap_or(0.0);
    let to = q.to.unwrap_or(f64::INFINITY);
    if !from.is_finite() || to.is_nan() || to < from {
        return Err(ApiError::invalid(
            "from",
            "from and to must be numbers with from <= to",
        ));
    }
    let every = q.every.unwrap_or(1);
    if !(1..=100_000).contains(&every) {
        return Err(ApiError::invalid(
            "every",
            "every must be between 1 and 100000",
        ));
    }
    let path = dir.join("run.mcap");
    if !path.is_file() {
        return Err(ApiError::not_found(format!("run {id:?} has no record")));
    }
    heavy(move || {
        let record = RunRecord::open(&path, Some(&[topics::TELEMETRY]))
            .map_err(|e| ApiError::conflict(format!("the record cannot be read: {e}")))?;
        let window = export::telemetry_window(&record, from, to, every, WINDOW_LIMIT + 1);
        let cut = window.len() > WINDOW_LIMIT;
        let mut window = window;
        let next_from = if cut {
            window.pop().and_then(|v| v["t"].as_f64())
        } else {
            None
        };
        Ok(Json(json!({
            "run_id": id,
            "from": from,
            "to": if to.is_finite() { json!(to) } else { Value::Null },
            "every": every,
            "count": window.len(),
            "next_from": next_from,
            "record_stopped": record.stopped,
            "telemetry": window,
        })))
    })
    .await
}

/// `DELETE /api/runs/{id}`: removes a finished run's folder.
// Operator role: issue 13 splits viewer and operator tokens; until then
// the one API token guards this route (the auth layer on every /api route).
pub async fn delete(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let dir = run_dir(&state, &id)?;
    if is_live(&state, &id) {
        return Err(ApiError::conflict(format!(
            "run {id:?} is still going: it can be deleted once it ends"
        )));
    }
    heavy(move || {
        std::fs::remove_dir_all(&dir)
            .map_err(|e| ApiError::internal(format!("deleting {}: {e}", dir.display())))
    })
    .await?;
    Ok(StatusCode::NO_CONTENT.into_response())
}

/// The one satisfiable byte range of a `Range` value for a file of `len`
/// bytes, written out in full (`bytes=FIRST-LAST`, LAST within the file);
/// `None` for several ranges, none satisfiable or nonsense. Written out
/// because RFC 9110 14.1.2 clamps a last byte past the end and a suffix
/// longer than the file to the file, where the file server answers 416.
pub fn single_satisfiable_range(value: &str, len: u64) -> Option<String> {
    let spec = value.trim().strip_prefix("bytes=")?;
    if spec.contains(',') || len == 0 {
        return None;
    }
    let (a, b) = spec.trim().split_once('-')?;
    let (a, b) = (a.trim(), b.trim());
    let num = |s: &str| s.parse::<u64>().ok();
    let (first, last) = match (a.is_empty(), b.is_empty()) {
        // The last n bytes.
        (true, false) => {
            let n = num(b).filter(|&n| n > 0)?;
            (len.saturating_sub(n), len - 1)
        }
        (false, true) => (num(a)?, len - 1),
        (false, false) => {
            let (first, last) = (num(a)?, num(b)?);
            (first <= last).then_some((first, last.min(len - 1)))?
        }
        (true, true) => return None,
    };
    (first < len).then(|| format!("bytes={first}-{last}"))
}

#[cfg(test)]
mod tests {
    use super::single_satisfiable_range;

    fn ok(value: &str, len: u64) -> bool {
        single_satisfiable_range(value, len).is_some()
    }

    #[test]
    fn only_one_satisfiable_range_is_kept() {
        assert!(ok("bytes=0-99", 100) && ok("bytes=50-", 100) && ok("bytes=-10", 100));
        let full = |v: &str, len| single_satisfiable_range(v, len).expect(v);
        assert_eq!(full("bytes=90-500", 100), "bytes=90-99", "clamped");
        assert_eq!(
            full("bytes=-500", 100),
            "bytes=0-99",
            "a suffix longer than the file"
        );
        assert_eq!(full("bytes=-10", 100), "bytes=90-99");
        assert_eq!(full("bytes=50-", 100), "bytes=50-99");
        assert!(!ok("bytes=100-", 100), "starts past the end");
        assert!(!ok("bytes=0-1,5-6", 100), "several ranges");
        assert!(!ok("bytes=5-1", 100) && !ok("items=0-1", 100) && !ok("bytes=-0", 100));
        assert!(!ok("bytes=x-y", 100) && !ok("bytes=-", 100) && !ok("bytes=-5", 0));
    }
}
