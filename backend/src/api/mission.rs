//! Mission control: `POST /api/mission/{start,pause,resume,abort}`,
//! `POST /api/estop` (latched) and `POST /api/estop/clear`. Commands go to
//! the control loop's channel; the reply says it was queued, and telemetry
//! shows when the loop acted on it (within one tick). Every command takes
//! an optional body `{"note": "..."}`: the operator's reason, written into
//! the run log just before the command. A command that does not apply now
//! (start while running, resume while the E-STOP is latched, clear when not
//! latched) is 409 with the reason; clearing the E-STOP leaves a running
//! mission paused until Resume.

use super::error::{body_bytes, parse_json, ApiError};
use super::state::AppState;
use crate::live::Refused;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::Json;
use rover::mission::MissionCommand;
use serde::Deserialize;
use serde_json::{json, Value};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CommandBody {
    note: Option<String>,
}

const MAX_NOTE: usize = 500;

type Reply = Result<(StatusCode, Json<Value>), ApiError>;

fn parse_note(body: Result<Bytes, BytesRejection>) -> Result<Option<String>, ApiError> {
    let bytes = body_bytes(body)?;
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Ok(None);
    }
    let body: CommandBody = parse_json(&bytes)?;
    match body.note {
        Some(n) if n.chars().count() > MAX_NOTE => Err(ApiError::invalid(
            "note",
            format!("at most {MAX_NOTE} characters"),
        )),
        note => Ok(note),
    }
}

fn send(
    state: &AppState,
    cmd: MissionCommand,
    name: &str,
    body: Result<Bytes, BytesRejection>,
) -> Reply {
    let note = parse_note(body)?;
    // The note goes first; after the mission ended `command` refuses it
    // like the command that follows.
    if let Some(note) = note {
        state
            .live
            .command(MissionCommand::Note(format!("{name}: {note}")));
    }
    match state.live.command_checked(cmd) {
        Ok(()) => Ok((StatusCode::ACCEPTED, Json(json!({ "queued": name })))),
        Err(Refused::Ended) => Err(ApiError::conflict(
            "the mission has ended; nothing to command",
        )),
        Err(Refused::NotNow(reason)) => Err(ApiError::conflict(format!("{name}: {reason}"))),
    }
}

pub async fn mission(
    State(state): State<AppState>,
    Path(action): Path<String>,
    body: Result<Bytes, BytesRejection>,
) -> Reply {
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
    send(&state, cmd, &action, body)
}

pub async fn estop(State(state): State<AppState>, body: Result<Bytes, BytesRejection>) -> Reply {
    send(&state, MissionCommand::Estop, "estop", body)
}

pub async fn estop_clear(
    State(state): State<AppState>,
    body: Result<Bytes, BytesRejection>,
) -> Reply {
    send(&state, MissionCommand::EstopClear, "estop_clear", body)
}
