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

use crate::server::AppState;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::State;
use axum::response::Response;
use futures_util::{SinkExt, StreamExt};
use serde::Deserialize;
use serde_json::{json, Value};
use std::time::Duration;
use tokio::sync::broadcast::error::RecvError;

const TELEMETRY_EVERY: Duration = Duration::from_millis(50);

pub async fn ws(ws: WebSocketUpgrade, State(state): State<AppState>) -> Response {
    ws.on_upgrade(move |socket| client(socket, state))
}

#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
enum ClientMessage {
    Subscribe { logs: LogFilter },
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct LogFilter {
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

impl LogFilter {
    fn accepts(&self, record: &Value) -> bool {
        let level = record["level"].as_str().unwrap_or("trace");
        let component = record["component"].as_str().unwrap_or("");
        level_rank(level) >= level_rank(&self.level)
            && (self.components.is_empty() || self.components.iter().any(|c| c == component))
    }
}

/// Records every viewer should hear about, subscribed or not.
fn is_event(record: &Value) -> bool {
    let msg = record["msg"].as_str().unwrap_or("");
    let level = record["level"].as_str().unwrap_or("");
    matches!(level, "warn" | "error")
        || matches!(
            msg,
            "abstract behaviour change"
                | "mission ends"
                | "E-STOP latched"
                | "E-STOP cleared"
                | "cansat_acquired"
                | "run starts"
                | "run ends"
        )
}

async fn client(socket: WebSocket, state: AppState) {
    let (mut tx, mut rx) = socket.split();
    let mut telemetry = state.live.telemetry.clone();
    telemetry.mark_changed();
    let mut logs = state.live.logs.subscribe();
    let mut filter: Option<LogFilter> = None;
    let mut ticker = tokio::time::interval(TELEMETRY_EVERY);
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        let outgoing = tokio::select! {
            _ = ticker.tick() => {
                if !telemetry.has_changed().unwrap_or(false) {
                    continue;
                }
                let t = telemetry.borrow_and_update().clone();
                match serde_json::to_value(&*t) {
                    Ok(data) => vec![json!({ "type": "telemetry", "data": data })],
                    Err(_) => continue,
                }
            }
            record = logs.recv() => match record {
                Ok(record) => {
                    let mut out = Vec::new();
                    if filter.as_ref().is_some_and(|f| f.accepts(&record)) {
                        out.push(json!({ "type": "log", "data": &*record }));
                    }
                    if is_event(&record) {
                        out.push(json!({ "type": "event", "data": &*record }));
                    }
                    out
                }
                Err(RecvError::Lagged(skipped)) => vec![json!({ "type": "event", "data": { "msg": "log records skipped: this viewer fell behind", "skipped": skipped } })],
                Err(RecvError::Closed) => {
                    logs = state.live.logs.subscribe();
                    continue;
                }
            },
            incoming = rx.next() => match incoming {
                Some(Ok(Message::Text(text))) => match serde_json::from_str::<ClientMessage>(&text) {
                    Ok(ClientMessage::Subscribe { logs }) => {
                        filter = Some(logs);
                        vec![json!({ "type": "event", "data": { "msg": "subscribed" } })]
                    }
                    Err(e) => vec![json!({ "type": "event", "data": { "msg": "message not understood", "error": e.to_string() } })],
                },
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => break,
                Some(Ok(_)) => continue,
            },
        };
        for message in outgoing {
            if tx
                .send(Message::Text(message.to_string().into()))
                .await
                .is_err()
            {
                return;
            }
        }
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
