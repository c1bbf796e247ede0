//! The frames API: `GET /api/camera/frame.jpg` (the latest frame),
//! `GET /api/camera/stream` (MJPEG, at most 15 frames a second to each
//! client) and `GET /api/camera/detection` (what the detector made of the
//! latest frame, as JSON). `?overlay=1` draws the mask tint, the blobs and
//! the sample patch; `?view=mask` shows the mask alone. Asking for frames
//! makes the control loop capture them (see `camera::tap`).

use super::calibration::active;
use super::error::ApiError;
use super::state::AppState;
use crate::camera::tap::LEASE;
use crate::camera::{mjpeg, Encoded, PublishedView, Variant};
use axum::body::Body;
use axum::extract::{Query, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::Json;
use rover::devices::{DeviceKind, DeviceStatus};
use rover::vision::VisionView;
use serde_json::{json, Value};
use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::watch;

/// A frame published longer ago than this is not "the latest" any more.
const FRESH: Duration = Duration::from_secs(1);
/// How long a request waits for the loop to capture a frame.
const WAIT: Duration = Duration::from_secs(3);

/// `overlay`, `view` and (for streams) `fps` from the query.
fn parse_query(q: &HashMap<String, String>, stream: bool) -> Result<(Variant, f64), ApiError> {
    for key in q.keys() {
        let known = matches!(key.as_str(), "overlay" | "view") || (stream && key == "fps");
        if !known {
            return Err(
                ApiError::bad_request(format!("unknown query parameter {key:?}")).with_field(key),
            );
        }
    }
    let overlay = match q.get("overlay").map(String::as_str) {
        None | Some("0" | "false") => false,
        Some("1" | "true") => true,
        Some(other) => {
            return Err(
                ApiError::bad_request(format!("overlay {other:?}: use 1 or 0"))
                    .with_field("overlay"),
            )
        }
    };
    let variant = match (q.get("view").map(String::as_str), overlay) {
        (None | Some("frame"), false) => Variant::Plain,
        (None | Some("frame"), true) => Variant::Overlay,
        (Some("mask"), false) => Variant::Mask,
        (Some("mask"), true) => {
            return Err(ApiError::invalid(
                "overlay",
                "the mask view has no overlay: use view=mask or overlay=1",
            ))
        }
        (Some(other), _) => {
            return Err(
                ApiError::bad_request(format!("view {other:?}: use frame or mask"))
                    .with_field("view"),
            )
        }
    };
    let fps = match q.get("fps") {
        None => mjpeg::MAX_FPS,
        Some(text) => {
            let fps: f64 = text.parse().map_err(|_| {
                ApiError::bad_request(format!("fps {text:?} is not a number")).with_field("fps")
            })?;
            if !(fps.is_finite() && (0.1..=mjpeg::MAX_FPS).contains(&fps)) {
                return Err(ApiError::invalid(
                    "fps",
                    format!("{fps}: must be 0.1..={}", mjpeg::MAX_FPS),
                ));
            }
            fps
        }
    };
    Ok((variant, fps))
}

/// The next value of `rx` within `within`, or None.
async fn next<T: Clone>(rx: &mut watch::Receiver<Option<T>>, within: Duration) -> Option<T> {
    tokio::time::timeout(within, async {
        loop {
            if rx.changed().await.is_err() {
                return None;
            }
            if let Some(v) = rx.borrow_and_update().clone() {
                return Some(v);
            }
        }
    })
    .await
    .ok()
    .flatten()
}

/// 503 saying why no frame came: the camera's failure when it has one.
fn no_frame(state: &AppState) -> ApiError {
    if state.live.run.borrow().summary.is_some() {
        return ApiError::unavailable("no camera frames: the mission has ended");
    }
    let t = state.live.telemetry.borrow().clone();
    let camera = t.devices.iter().find(|d| d.kind == DeviceKind::Blobfinder);
    match camera {
        Some(d) if d.status == DeviceStatus::Failed => ApiError::unavailable(format!(
            "the blobfinder's camera has failed: {}",
            d.error.as_deref().unwrap_or("no error given")
        )),
        _ => ApiError::unavailable(format!(
            "no frame from the camera within {} s",
            WAIT.as_secs()
        )),
    }
}

/// A fresh processed frame: the latest if recent, else the next one.
pub async fn fresh_view(state: &AppState) -> Result<Arc<PublishedView>, ApiError> {
    state.camera.demand.lease(LEASE);
    let mut rx = state.camera.frames();
    if let Some(p) = rx.borrow_and_update().clone().filter(|p| p.fresh(FRESH)) {
        return Ok(p);
    }
    // An ended mission makes no more frames: say so at once, not after WAIT.
    if state.live.run.borrow().summary.is_some() {
        return Err(no_frame(state));
    }
    next(&mut rx, WAIT).await.ok_or_else(|| no_frame(state))
}

fn frame_headers(e: &Encoded) -> [(header::HeaderName, String); 4] {
    [
        (header::CONTENT_TYPE, "image/jpeg".into()),
        (header::CACHE_CONTROL, "no-store".into()),
        (
            header::HeaderName::from_static("x-frame-index"),
            e.index.to_string(),
        ),
        (
            header::HeaderName::from_static("x-frame-time"),
            format!("{:.3}", e.stamp),
        ),
    ]
}

pub async fn frame(
    State(state): State<AppState>,
    Query(q): Query<HashMap<String, String>>,
) -> Result<Response, ApiError> {
    let (variant, _) = parse_query(&q, false)?;
    active(&state)?;
    state.camera.demand.lease(LEASE);
    let mut rx = state.camera.subscribe(variant);
    let current = rx
        .borrow_and_update()
        .clone()
        .filter(|e| e.published.elapsed() < FRESH);
    let encoded = match current {
        Some(e) => e,
        None => next(&mut rx, WAIT).await.ok_or_else(|| no_frame(&state))?,
    };
    Ok((frame_headers(&encoded), encoded.jpeg.clone()).into_response())
}

pub async fn stream(
    State(state): State<AppState>,
    Query(q): Query<HashMap<String, String>>,
) -> Result<Response, ApiError> {
    let (variant, fps) = parse_query(&q, true)?;
    active(&state)?;
    let demand = state.camera.demand.stream();
    let mut rx = state.camera.subscribe(variant);
    if rx
        .borrow()
        .as_ref()
        .is_some_and(|e| e.published.elapsed() < FRESH)
    {
        rx.mark_changed();
    }
    let body = Body::from_stream(mjpeg::stream(rx, fps, demand));
    Ok((
        [
            (header::CONTENT_TYPE, mjpeg::content_type()),
            (header::CACHE_CONTROL, "no-store".to_string()),
        ],
        body,
    )
        .into_response())
}

/// What the detector made of one frame.
pub fn detection_json(v: &VisionView) -> Value {
    let d = &v.detection;
    json!({
        "frame_index": v.frame.index,
        "t": v.stamp,
        "width": v.frame.width(),
        "height": v.frame.height(),
        "patch_rect": v.patch,
        "patch": d.patch,
        "patch_valid_fraction": d.patch.valid_fraction(),
        "drift": d.drift,
        "max_drift": v.max_patch_drift,
        "fallback": d.fallback,
        "has_reference": v.has_reference,
        "thresholds": d.thresholds,
        "mask_pixels": d.mask.as_ref().map_or(0, |m| m.count_ones()),
        "blobs": d.blobs.blobs,
        "profile": v.profile,
        "revision": v.revision,
    })
}

pub async fn detection(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    active(&state)?;
    let p = fresh_view(&state).await?;
    Ok(Json(detection_json(&p.view)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(pairs: &[(&str, &str)]) -> HashMap<String, String> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn query_parameters_choose_the_view_and_are_checked() {
        assert_eq!(parse_query(&q(&[]), false).unwrap().0, Variant::Plain);
        assert_eq!(
            parse_query(&q(&[("overlay", "1")]), false).unwrap().0,
            Variant::Overlay
        );
        assert_eq!(
            parse_query(&q(&[("view", "mask")]), true).unwrap(),
            (Variant::Mask, 15.0)
        );
        assert_eq!(parse_query(&q(&[("fps", "5")]), true).unwrap().1, 5.0);
        for (pairs, stream, status, field) in [
            (vec![("fps", "30")], true, 422, "fps"),
            (vec![("fps", "5")], false, 400, "fps"),
            (vec![("fps", "x")], true, 400, "fps"),
            (vec![("overlay", "yes")], false, 400, "overlay"),
            (
                vec![("view", "mask"), ("overlay", "1")],
                false,
                422,
                "overlay",
            ),
            (vec![("view", "thermal")], false, 400, "view"),
        ] {
            let e = parse_query(&q(&pairs), stream).unwrap_err();
            assert_eq!(e.status.as_u16(), status, "{pairs:?}");
            assert_eq!(e.field.as_deref(), Some(field), "{pairs:?}");
        }
    }
}
