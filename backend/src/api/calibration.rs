//! The calibration API: `GET/PUT /api/calibration` (the running
//! blobfinder's settings), `POST /api/calibration/sample` (take the
//! reference from the live patch), and profiles under `calibration/`:
//! `GET /api/calibration/profiles`, `GET/PUT /api/calibration/profiles/{name}`
//! and `POST /api/calibration/profiles/{name}/activate`.
//!
//! A calibration is checked here, against the running camera's frame size
//! and controls, before it is sent (422 naming the field, and nothing
//! changes); the control loop applies it at its next tick, from the next
//! frame on, and the reply waits for the loop to say so.

use super::camera::fresh_view;
use super::error::{body_bytes, parse_json, ApiError};
use super::names::check_name;
use super::state::AppState;
use crate::profiles::{self, ProfileError};
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::Json;
use rover::devices::CameraControlSupport;
use rover::mission::MissionCommand;
use rover::vision::{Calibration, CalibrationError, CalibrationState, VisionConfig};
use serde_json::{json, Value};
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Ids of `SetCalibration` commands, to match the loop's answers.
static NEXT_ID: AtomicU64 = AtomicU64::new(1);

/// How long a request waits for the loop to apply a calibration before it
/// answers 202 (queued) instead.
const APPLY_WAIT: Duration = Duration::from_secs(5);

/// The running blobfinder's calibration, or 409 saying why there is none.
pub fn active(state: &AppState) -> Result<Arc<CalibrationState>, ApiError> {
    if let Some(s) = state.live.calibration.borrow().clone() {
        return Ok(s);
    }
    let run = state.live.run.borrow().clone();
    Err(ApiError::conflict(match (run.config, run.error) {
        (Some(c), _) => format!(
            "this rover ({}) has no camera blobfinder to calibrate",
            c.config_name
        ),
        (None, Some(e)) => format!("the mission did not start: {e}"),
        (None, None) => "the mission is still starting".into(),
    }))
}

fn state_json(s: &CalibrationState) -> Value {
    json!({
        "calibration": s.calibration,
        "profile": s.profile,
        "frame": { "width": s.frame_width, "height": s.frame_height },
        "camera_controls": s.camera_controls,
        "revision": s.revision,
    })
}

fn invalid(e: CalibrationError) -> ApiError {
    ApiError::invalid(&e.field, e.to_string())
}

fn check(cal: &Calibration, s: &CalibrationState) -> Result<(), ApiError> {
    cal.validate(&s.base_config(), s.camera_controls)
        .map(|_| ())
        .map_err(invalid)
}

fn parse_calibration(body: Result<Bytes, BytesRejection>) -> Result<Calibration, ApiError> {
    parse_json(&body_bytes(body)?)
}

/// Sends the calibration to the loop and waits for its outcome.
async fn apply(
    state: &AppState,
    calibration: Calibration,
    profile: Option<String>,
) -> Result<Response, ApiError> {
    let id = NEXT_ID.fetch_add(1, Ordering::Relaxed);
    let mut rx = state.live.calibration.clone();
    rx.borrow_and_update();
    let sent = state.live.command(MissionCommand::SetCalibration {
        id,
        calibration: Box::new(calibration),
        profile,
    });
    if !sent {
        return Err(ApiError::conflict(
            "the mission has ended; nothing to calibrate",
        ));
    }
    let outcome = tokio::time::timeout(APPLY_WAIT, async {
        loop {
            if rx.changed().await.is_err() {
                return None;
            }
            let s = rx.borrow_and_update().clone();
            if let Some(s) = s.filter(|s| s.last_outcome.as_ref().is_some_and(|o| o.id == id)) {
                return Some(s);
            }
        }
    })
    .await;
    match outcome {
        Ok(Some(s)) => match s.last_outcome.as_ref().and_then(|o| o.error.clone()) {
            None => Ok(Json(state_json(&s)).into_response()),
            Some(e) => Err(invalid(e)),
        },
        Ok(None) => Err(ApiError::conflict(
            "the mission ended before the calibration was applied",
        )),
        Err(_) => Ok((
            StatusCode::ACCEPTED,
            Json(json!({ "queued": "calibration" })),
        )
            .into_response()),
    }
}

pub async fn get(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    let s = active(&state)?;
    Ok(Json(state_json(&s)))
}

pub async fn put(
    State(state): State<AppState>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let cal = parse_calibration(body)?;
    let s = active(&state)?;
    check(&cal, &s)?;
    apply(&state, cal, None).await
}

/// The reference becomes the live patch of a fresh frame: what a field
/// team does when the light has changed for good.
pub async fn sample(State(state): State<AppState>) -> Result<Response, ApiError> {
    let s = active(&state)?;
    let p = fresh_view(&state).await?;
    let v = &p.view;
    let mut cal = s.calibration.clone();
    if v.patch != cal.vision.patch {
        return Err(ApiError::conflict(
            "the sample patch moved since the last frame; sample again",
        ));
    }
    let live = v.detection.patch;
    if live.valid_fraction() < cal.vision.min_patch_valid_fraction {
        return Err(ApiError::invalid(
            "vision.reference",
            format!(
                "only {:.0} % of the patch is bright enough to sample (min_patch_valid_fraction {})",
                live.valid_fraction() * 100.0,
                cal.vision.min_patch_valid_fraction
            ),
        ));
    }
    cal.vision.reference = Some(live);
    check(&cal, &s)?;
    apply(&state, cal, None).await
}

pub async fn profiles(State(state): State<AppState>) -> Json<Value> {
    let active = state
        .live
        .calibration
        .borrow()
        .as_ref()
        .and_then(|s| s.profile.clone());
    Json(json!({
        "profiles": profiles::list(&state.calibration_dir),
        "active": active,
    }))
}

fn profile_error(e: ProfileError) -> ApiError {
    match e {
        ProfileError::NotFound(_) => ApiError::not_found(e.to_string()),
        ProfileError::Invalid { ref error, .. } => {
            let field = error.field.clone();
            ApiError::invalid(
                if field.is_empty() { "profile" } else { &field },
                e.to_string(),
            )
        }
        ProfileError::Io { .. } => ApiError::internal(e.to_string()),
    }
}

pub async fn get_profile(
    State(state): State<AppState>,
    Path(name): Path<String>,
) -> Result<Json<Value>, ApiError> {
    check_name("profile", &name)?;
    let cal = profiles::load(&state.calibration_dir, &name).map_err(profile_error)?;
    Ok(Json(json!({ "name": name, "calibration": cal })))
}

/// Reads and checks a profile body for a camera of `base`'s frame size,
/// any controls allowed: what `PUT /api/calibration/profiles/{name}` runs
/// (and the fuzzers, through `crate::untrusted`).
pub(crate) fn parse_profile(bytes: &[u8], base: &VisionConfig) -> Result<Calibration, ApiError> {
    let cal: Calibration = parse_json(bytes)?;
    let any_controls = CameraControlSupport {
        gain: true,
        exposure: true,
        white_balance_lock: true,
    };
    cal.validate(base, any_controls).map_err(invalid)?;
    Ok(cal)
}

/// Saves a profile: the body's calibration, or the active one when the
/// body is empty. 201 new, 200 replaced (`?overwrite=true`), 409 exists.
pub async fn put_profile(
    State(state): State<AppState>,
    Path(name): Path<String>,
    Query(q): Query<HashMap<String, String>>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    check_name("profile", &name)?;
    let bytes = body_bytes(body)?;
    let running = state.live.calibration.borrow().clone();
    // Checked against the running camera's frame size when there is one;
    // controls are checked on activation (a profile may be for another camera).
    let base = running
        .as_ref()
        .map_or_else(VisionConfig::default, |s| s.base_config());
    let cal: Calibration = if bytes.iter().all(u8::is_ascii_whitespace) {
        active(&state)?.calibration.clone()
    } else {
        parse_profile(&bytes, &base)?
    };
    let existed = profiles::exists(&state.calibration_dir, &name);
    if existed && q.get("overwrite").is_none_or(|v| v != "true") {
        return Err(ApiError::conflict(format!(
            "profile {name:?} exists; PUT with ?overwrite=true to replace it"
        )));
    }
    profiles::save(&state.calibration_dir, &name, &cal).map_err(profile_error)?;
    let status = if existed {
        StatusCode::OK
    } else {
        StatusCode::CREATED
    };
    Ok((status, Json(json!({ "name": name, "calibration": cal }))).into_response())
}

pub async fn activate(
    State(state): State<AppState>,
    Path(name): Path<String>,
) -> Result<Response, ApiError> {
    check_name("profile", &name)?;
    let cal = profiles::load(&state.calibration_dir, &name).map_err(profile_error)?;
    let s = active(&state)?;
    check(&cal, &s)?;
    apply(&state, cal, Some(name)).await
}
