//! `GET /api/runs` (every run under the runs folder, newest first) and
//! `GET /api/runs/{id}/log.jsonl`: the run's log, downloadable while the
//! run is still going, with HTTP Range support so a download that broke
//! off over a flaky field link resumes where it stopped.

use super::error::ApiError;
use super::names::check_name;
use crate::server::AppState;
use axum::body::Body;
use axum::extract::{Path, Request, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::{json, Value};
use tower::ServiceExt;
use tower_http::services::ServeFile;

pub async fn list(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    let current = state.live.run.borrow().id.clone();
    let mut runs = Vec::new();
    let entries = match std::fs::read_dir(&state.runs_dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok(Json(json!({ "runs": [] })))
        }
        Err(e) => return Err(ApiError::internal(format!("runs folder: {e}"))),
    };
    for entry in entries.flatten() {
        let Some(id) = entry.file_name().to_str().map(String::from) else {
            continue;
        };
        if check_name("run", &id).is_err() || !entry.path().join("log.jsonl").is_file() {
            continue;
        }
        let log = entry.path().join("log.jsonl");
        let meta = std::fs::metadata(&log).ok();
        let modified = meta.as_ref().and_then(|m| m.modified().ok());
        let summary: Option<Value> = std::fs::read_to_string(entry.path().join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        runs.push((
            modified,
            json!({
                "id": id,
                "live": current.as_deref() == Some(id.as_str()) && summary.is_none(),
                "log_bytes": meta.map(|m| m.len()),
                "modified": modified.map(|m| humantime::format_rfc3339_seconds(m).to_string()),
                "summary": summary,
            }),
        ));
    }
    runs.sort_by_key(|r| std::cmp::Reverse(r.0));
    Ok(Json(
        json!({ "runs": runs.into_iter().map(|r| r.1).collect::<Vec<_>>() }),
    ))
}

pub async fn log(
    State(state): State<AppState>,
    Path(id): Path<String>,
    req: Request,
) -> Result<Response, ApiError> {
    check_name("run", &id)?;
    let path = state.runs_dir.join(&id).join("log.jsonl");
    if !path.is_file() {
        return Err(ApiError::not_found(format!("no run {id:?}")));
    }
    // RFC 9110 14.2: a server may ignore Range. One satisfiable range is
    // served as 206; anything else (several ranges, none satisfiable,
    // nonsense) gets the whole file with 200 rather than a 416.
    let mut req = req;
    let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    let keep = req
        .headers()
        .get(header::RANGE)
        .and_then(|v| v.to_str().ok())
        .map(|v| single_satisfiable_range(v, len));
    if keep == Some(false) || (keep.is_none() && req.headers().contains_key(header::RANGE)) {
        req.headers_mut().remove(header::RANGE);
    }
    let mut response = ServeFile::new_with_mime(
        &path,
        &"application/x-ndjson"
            .parse()
            .map_err(|_| ApiError::internal("mime"))?,
    )
    .oneshot(req)
    .await
    .map_err(|e| ApiError::internal(format!("reading the log: {e}")))?
    .map(Body::new)
    .into_response();
    let disposition = format!("attachment; filename=\"{id}.log.jsonl\"");
    if let Ok(v) = disposition.parse() {
        response
            .headers_mut()
            .insert(header::CONTENT_DISPOSITION, v);
    }
    Ok(response)
}

/// Whether `value` is one byte range (`bytes=a-b`, `bytes=a-`, `bytes=-n`)
/// that a file of `len` bytes can satisfy.
pub fn single_satisfiable_range(value: &str, len: u64) -> bool {
    let Some(spec) = value.trim().strip_prefix("bytes=") else {
        return false;
    };
    if spec.contains(',') {
        return false;
    }
    let Some((a, b)) = spec.trim().split_once('-') else {
        return false;
    };
    let (a, b) = (a.trim(), b.trim());
    let num = |s: &str| s.parse::<u64>().ok();
    match (a.is_empty(), b.is_empty()) {
        // The last n bytes: satisfiable when n > 0 and the file is not empty.
        (true, false) => num(b).is_some_and(|n| n > 0 && len > 0),
        (false, true) => num(a).is_some_and(|first| first < len),
        (false, false) => match (num(a), num(b)) {
            (Some(first), Some(last)) => first <= last && first < len,
            _ => false,
        },
        (true, true) => false,
    }
}

#[cfg(test)]
mod tests {
    use super::single_satisfiable_range as ok;

    #[test]
    fn only_one_satisfiable_range_is_kept() {
        assert!(ok("bytes=0-99", 100) && ok("bytes=50-", 100) && ok("bytes=-10", 100));
        assert!(
            ok("bytes=90-500", 100),
            "a last byte past the end is clamped"
        );
        assert!(!ok("bytes=100-", 100), "starts past the end");
        assert!(!ok("bytes=0-1,5-6", 100), "several ranges");
        assert!(!ok("bytes=5-1", 100) && !ok("items=0-1", 100) && !ok("bytes=-0", 100));
        assert!(!ok("bytes=x-y", 100) && !ok("bytes=-", 100) && !ok("bytes=-5", 0));
    }
}
