//! `GET /api/runs/{id}/frame.jpg?t=SECONDS`: the recorded camera frame at
//! mission time `t` or the last one before it, for the console's replay;
//! `GET /api/runs/{id}/frames`: how many frames there are and the times of
//! the first and the last (the console asks for no frame before the first).
//!
//! A run's frame index (`rover::record::frames`: each frame's log time and
//! chunk, read from the MCAP index) is built once and kept for the last
//! `CACHED_RUNS` runs asked for, keyed by the file's length and modification
//! time, so a record that grows (the run goes on) is indexed afresh. A
//! request then reads and decompresses one chunk. Both run on the record
//! pool of `runs` (the blocking pool, a few at a time), never on the async
//! workers. A frame of a finished record never changes: it is sent with an
//! `ETag` (its log time) and cached for a year; one of a record still being
//! written may yet be followed by a later frame before `t`, so it must be
//! revalidated.

use super::error::ApiError;
use super::runs::{heavy, is_live, run_dir};
use super::state::AppState;
use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use rover::record::frames::{FrameError, FrameIndex};
use serde::Deserialize;
use serde_json::{json, Value};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::SystemTime;

/// Runs whose frame index is kept.
pub const CACHED_RUNS: usize = 4;

/// A record file as it was when indexed.
#[derive(Debug, Clone, PartialEq)]
struct Key {
    path: PathBuf,
    len: u64,
    modified: Option<SystemTime>,
}

/// The last runs indexed, the most recent first.
static CACHE: Mutex<Vec<(Key, Arc<FrameIndex>)>> = Mutex::new(Vec::new());

fn record_error(e: FrameError) -> ApiError {
    if e.is_not_found() {
        ApiError::not_found("this run has no record (run.mcap)")
    } else {
        ApiError::conflict(format!("the record's frames cannot be read: {e}"))
    }
}

/// The frame index of the record at `path`, from the cache or built now.
fn index_of(path: PathBuf) -> Result<Arc<FrameIndex>, ApiError> {
    let meta = std::fs::metadata(&path).map_err(|source| {
        record_error(FrameError::Io {
            path: path.display().to_string(),
            source,
        })
    })?;
    let key = Key {
        path,
        len: meta.len(),
        modified: meta.modified().ok(),
    };
    {
        let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(i) = cache.iter().position(|(k, _)| *k == key) {
            let entry = cache.remove(i);
            let index = entry.1.clone();
            cache.insert(0, entry);
            return Ok(index);
        }
    }
    // Built outside the lock: another run's request need not wait for it.
    let index = Arc::new(FrameIndex::open(&key.path).map_err(record_error)?);
    let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    cache.retain(|(k, _)| k.path != key.path);
    cache.insert(0, (key, index.clone()));
    cache.truncate(CACHED_RUNS);
    Ok(index)
}

/// `GET /api/runs/{id}/frames`: `{run_id, count, first_t, last_t,
/// finished}` (times in mission seconds, null without frames; `finished`:
/// the record is complete and will not grow).
pub async fn frames(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Value>, ApiError> {
    let dir = run_dir(&state, &id)?;
    heavy(move || {
        let index = index_of(dir.join("run.mcap"))?;
        Ok(Json(json!({
            "run_id": id,
            "count": index.len(),
            "first_t": index.first().map(|f| f.t),
            "last_t": index.last().map(|f| f.t),
            "finished": index.finished,
        })))
    })
    .await
}

#[derive(Debug, Deserialize)]
pub struct FrameQuery {
    pub t: Option<String>,
}

/// `t` as mission seconds: a finite number, 0 or more.
fn parse_t(t: Option<&str>) -> Result<f64, ApiError> {
    let bad = |what: &str| {
        ApiError::bad_request(format!(
            "t: {what}; give the mission time in seconds, e.g. ?t=12.5"
        ))
        .with_field("t")
    };
    let text = t.ok_or_else(|| bad("missing"))?;
    let t: f64 = text
        .trim()
        .parse()
        .map_err(|_| bad(&format!("{text:?} is not a number")))?;
    if !t.is_finite() || t < 0.0 {
        return Err(bad(&format!(
            "{text:?} is not a finite number of seconds, 0 or more"
        )));
    }
    Ok(t)
}

/// What a request found: the frame, or that the client's copy is current.
enum Found {
    Frame {
        jpeg: Vec<u8>,
        etag: String,
        t: f64,
        immutable: bool,
    },
    NotModified(String),
}

pub async fn frame(
    State(state): State<AppState>,
    Path(id): Path<String>,
    Query(q): Query<FrameQuery>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let dir = run_dir(&state, &id)?;
    let t = parse_t(q.t.as_deref())?;
    let live = is_live(&state, &id);
    let if_none_match = headers
        .get(header::IF_NONE_MATCH)
        .and_then(|v| v.to_str().ok())
        .map(String::from);
    let found = heavy(move || {
        let index = index_of(dir.join("run.mcap"))?;
        let first = index
            .first()
            .ok_or_else(|| ApiError::not_found(format!("run {id:?} recorded no camera frames")))?;
        let f = index.at_or_before(t).ok_or_else(|| {
            ApiError::not_found(format!(
                "run {id:?} has no camera frame at or before t={t} s: its first is at {} s",
                first.t
            ))
        })?;
        let etag = format!("\"{}\"", f.log_time);
        if if_none_match
            .as_deref()
            .is_some_and(|v| v.split(',').any(|e| e.trim() == etag))
        {
            return Ok(Found::NotModified(etag));
        }
        let jpeg = index.jpeg(f).map_err(record_error)?;
        Ok(Found::Frame {
            jpeg,
            etag,
            t: f.t,
            immutable: index.finished && !live,
        })
    })
    .await?;
    let value = |s: &str| HeaderValue::from_str(s).map_err(|_| ApiError::internal("header value"));
    match found {
        Found::NotModified(etag) => {
            Ok((StatusCode::NOT_MODIFIED, [(header::ETAG, value(&etag)?)]).into_response())
        }
        Found::Frame {
            jpeg,
            etag,
            t,
            immutable,
        } => {
            let cache = if immutable {
                "private, max-age=31536000, immutable"
            } else {
                "private, no-cache"
            };
            Ok((
                StatusCode::OK,
                [
                    (header::CONTENT_TYPE, HeaderValue::from_static("image/jpeg")),
                    (header::ETAG, value(&etag)?),
                    (header::CACHE_CONTROL, HeaderValue::from_static(cache)),
                    (
                        header::HeaderName::from_static("x-frame-t"),
                        value(&t.to_string())?,
                    ),
                ],
                jpeg,
            )
                .into_response())
        }
    }
}
