//! `GET /api/ws`: one WebSocket per viewer carrying
//! `{"type": "telemetry" | "log" | "event", "data": {...}}`.
//!
//! Telemetry goes out at up to 20 Hz (the newest snapshot each time: a slow
//! viewer misses frames, never holds one up). Log records go out only after
//! the client subscribes with
//! `{"type": "subscribe", "logs": {"components": [...], "level": "info"}}`
//! (an empty component list means all). Events (behaviour changes, the
//! mission ending, E-STOP, warnings and errors) go to every client.
//! Each client is its own task; one that never reads stalls only itself.
//!
//! `{"type": "estop"}` latches the E-STOP over this socket (any client
//! that holds one may, viewers included, as over HTTP), answered with
//! `{"type": "estop", "data": {"queued": "estop"}}` or, once the mission
//! has ended, `{"type": "estop", "data": {"error": "..."}}`. The console
//! sends it here as well as by `POST /api/estop`: the socket is open
//! already and past the HTTP server's connection caps, so no crowd of
//! connections stands between the button and the control loop.

use super::state::AppState;
use crate::live::Refused;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::State;
use axum::response::Response;
use futures_util::{SinkExt, StreamExt};
use rover::mission::MissionCommand;
use serde::Deserialize;
use serde_json::{json, Value};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::broadcast;
use tokio::sync::broadcast::error::RecvError;

/// At most 20 snapshots a second per viewer.
const TELEMETRY_EVERY: Duration = Duration::from_millis(50);

/// The largest message a viewer may send: a subscription is a few dozen
/// bytes, and the default (64 MiB) would let one client make the server
/// buffer and parse that much.
pub const MAX_CLIENT_MESSAGE: usize = 4096;

/// Components a subscription may name (each log record is checked
/// against every one of them).
pub const MAX_COMPONENTS: usize = 32;

pub async fn ws(ws: WebSocketUpgrade, State(state): State<AppState>) -> Response {
    ws.max_message_size(MAX_CLIENT_MESSAGE)
        .max_frame_size(MAX_CLIENT_MESSAGE)
        .on_upgrade(move |socket| client(socket, state))
}

#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub(crate) enum ClientMessage {
    Subscribe {
        logs: LogFilter,
    },
    /// A struct variant so that anything sent with it is refused (serde
    /// lets extra fields past a unit variant of an internally tagged enum).
    Estop {},
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct LogFilter {
    #[serde(default)]
    components: Vec<String>,
    #[serde(default = "default_level")]
    level: String,
}

fn default_level() -> String {
    "info".into()
}

fn level_rank(level: &str) -> u8 {
    match level {
        "error" => 5,
        "warn" => 4,
        "info" => 3,
        "debug" => 2,
        _ => 1,
    }
}

/// Reads one message from a viewer; the error says what is wrong with it.
pub(crate) fn parse_client_message(text: &str) -> Result<ClientMessage, String> {
    let message: ClientMessage = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let ClientMessage::Subscribe { logs } = &message else {
        return Ok(message);
    };
    if logs.components.len() > MAX_COMPONENTS {
        return Err(format!(
            "logs.components: {} names is more than the {MAX_COMPONENTS} allowed",
            logs.components.len()
        ));
    }
    if level_rank(&logs.level) == 1 && logs.level != "trace" {
        return Err(format!(
            "logs.level: {:?} is not one of error, warn, info, debug, trace",
            logs.level
        ));
    }
    Ok(message)
}

impl LogFilter {
    fn accepts(&self, record: &Value) -> bool {
        let level = record["level"].as_str().unwrap_or("trace");
        let component = record["component"].as_str().unwrap_or("");
        level_rank(level) >= level_rank(&self.level)
            && (self.components.is_empty() || self.components.iter().any(|c| c == component))
    }
}

async fn client(socket: WebSocket, state: AppState) {
    let (mut tx, mut rx) = socket.split();
    let mut telemetry = state.telemetry_json.clone();
    telemetry.mark_changed();
    let mut events = state.live.events.subscribe();
    // Subscribed to the log only once asked, so records wake no one else.
    let mut logs: Option<(broadcast::Receiver<Arc<Value>>, LogFilter)> = None;
    let mut last_sent = tokio::time::Instant::now() - TELEMETRY_EVERY;
    let mut telemetry_done = false;
    loop {
        let outgoing: Vec<String> = tokio::select! {
            changed = telemetry.changed(), if !telemetry_done => {
                if changed.is_err() {
                    // No more snapshots will come; keep serving logs and events.
                    telemetry_done = true;
                    continue;
                }
                // At most one snapshot per TELEMETRY_EVERY; the newest wins.
                tokio::time::sleep_until(last_sent + TELEMETRY_EVERY).await;
                last_sent = tokio::time::Instant::now();
                let json = telemetry.borrow_and_update().clone();
                vec![format!("{{\"type\":\"telemetry\",\"data\":{json}}}")]
            }
            event = events.recv() => match event {
                Ok(record) => vec![json!({ "type": "event", "data": &*record }).to_string()],
                Err(RecvError::Lagged(skipped)) => vec![lagged(skipped)],
                Err(RecvError::Closed) => {
                    events = state.live.events.subscribe();
                    continue;
                }
            },
            record = next_log(&mut logs) => match record {
                Ok(record) => {
                    if logs.as_ref().is_some_and(|(_, f)| f.accepts(&record)) {
                        vec![json!({ "type": "log", "data": &*record }).to_string()]
                    } else {
                        continue;
                    }
                }
                Err(RecvError::Lagged(skipped)) => vec![lagged(skipped)],
                Err(RecvError::Closed) => {
                    logs = None;
                    continue;
                }
            },
            incoming = rx.next() => match incoming {
                Some(Ok(Message::Text(text))) => match parse_client_message(&text) {
                    Ok(ClientMessage::Subscribe { logs: filter }) => {
                        logs = Some((state.live.logs.subscribe(), filter));
                        vec![json!({ "type": "event", "data": { "msg": "subscribed" } }).to_string()]
                    }
                    Ok(ClientMessage::Estop {}) => vec![estop(&state)],
                    Err(e) => vec![json!({ "type": "event", "data": { "msg": "message not understood", "error": e } }).to_string()],
                },
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => break,
                Some(Ok(_)) => continue,
            },
        };
        for message in outgoing {
            if tx.send(Message::Text(message.into())).await.is_err() {
                return;
            }
        }
    }
}

/// Latches the E-STOP, as `POST /api/estop` does; the answer to send back.
fn estop(state: &AppState) -> String {
    let data = match state.live.command_checked(MissionCommand::Estop) {
        Ok(()) => json!({ "queued": "estop" }),
        Err(Refused::Ended) => json!({ "error": "the mission has ended; nothing to command" }),
        Err(Refused::NotNow(reason)) => json!({ "error": format!("estop: {reason}") }),
    };
    json!({ "type": "estop", "data": data }).to_string()
}

fn lagged(skipped: u64) -> String {
    json!({ "type": "event", "data": { "msg": "log records skipped: this viewer fell behind", "skipped": skipped } }).to_string()
}

/// The next log record, or never when not subscribed.
async fn next_log(
    logs: &mut Option<(broadcast::Receiver<Arc<Value>>, LogFilter)>,
) -> Result<Arc<Value>, RecvError> {
    match logs {
        Some((rx, _)) => rx.recv().await,
        None => std::future::pending().await,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filters_by_component_and_level() {
        let f = LogFilter {
            components: vec!["controller".into()],
            level: "info".into(),
        };
        assert!(f.accepts(&json!({ "component": "controller", "level": "warn" })));
        assert!(!f.accepts(&json!({ "component": "controller", "level": "debug" })));
        assert!(!f.accepts(&json!({ "component": "sim", "level": "error" })));
        let all = LogFilter {
            components: vec![],
            level: "debug".into(),
        };
        assert!(all.accepts(&json!({ "component": "sim", "level": "debug" })));
    }
}
