//! Mission control: `POST /api/mission/{start,pause,resume,abort}`,
//! `POST /api/estop` (latched) and `POST /api/estop/clear`. Commands go to
//! the control loop's channel; the reply says it was queued, and telemetry
//! shows when the loop acted on it (within one tick).

use super::error::ApiError;
use crate::server::AppState;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::Json;
use rover::mission::MissionCommand;
use serde_json::{json, Value};

fn send(
    state: &AppState,
    cmd: MissionCommand,
    name: &str,
) -> Result<(StatusCode, Json<Value>), ApiError> {
    if state.live.command(cmd) {
        Ok((StatusCode::ACCEPTED, Json(json!({ "queued": name }))))
    } else {
        Err(ApiError::conflict(
            "the mission has ended; nothing to command",
        ))
    }
}

pub async fn mission(
    State(state): State<AppState>,
    Path(action): Path<String>,
) -> Result<(StatusCode, Json<Value>), ApiError> {
    let cmd = match action.as_str() {
        "start" => MissionCommand::Start,
        "pause" => MissionCommand::Pause,
        "resume" => MissionCommand::Resume,
        "abort" => MissionCommand::Abort,
        other => {
            return Err(ApiError::not_found(format!(
                "no mission action {other:?} (start, pause, resume, abort)"
            )))
        }
    };
    send(&state, cmd, &action)
}

pub async fn estop(State(state): State<AppState>) -> Result<(StatusCode, Json<Value>), ApiError> {
    send(&state, MissionCommand::Estop, "estop")
}

pub async fn estop_clear(
    State(state): State<AppState>,
) -> Result<(StatusCode, Json<Value>), ApiError> {
    send(&state, MissionCommand::EstopClear, "estop_clear")
}
