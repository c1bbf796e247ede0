//! A served mission live in Foxglove (`--foxglove-bind`): a client speaking
//! the Foxglove WebSocket protocol (subprotocol `foxglove.sdk.v1`) is told
//! the server and its channels, subscribes to the telemetry and gets it as
//! the console does; a non-loopback address is refused without
//! `--foxglove-allow-remote`.

use crate::common::{repo, scratch};
use futures_util::{SinkExt, StreamExt};
use serde_json::{json, Value};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::Message;

/// `comeback sim` with the console and the Foxglove server on free ports;
/// its stderr goes to `runs/stderr.log`.
fn start_sim(runs: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_comeback"))
        .env("COMEBACK_DATA_DIR", runs.join("data"))
        .args([
            "sim",
            "--bind",
            "127.0.0.1:0",
            "--foxglove-bind",
            "127.0.0.1:0",
        ])
        .args(["--runs-dir", runs.to_str().expect("utf8")])
        .current_dir(repo(""))
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(runs.join("stderr.log")).expect("stderr file"))
        .spawn()
        .expect("starts")
}

/// The `ws://` URL of the `foxglove:` line on stderr, polled for up to 60 s.
async fn foxglove_url(runs: &Path) -> String {
    for _ in 0..600 {
        let log = std::fs::read_to_string(runs.join("stderr.log")).unwrap_or_default();
        if let Some(line) = log.lines().find(|l| l.starts_with("foxglove: ws://")) {
            let url = line["foxglove: ".len()..]
                .split_whitespace()
                .next()
                .expect("url");
            assert!(
                line.contains("Foxglove WebSocket"),
                "says how to open it: {line}"
            );
            return url.to_string();
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let log = std::fs::read_to_string(runs.join("stderr.log")).unwrap_or_default();
    panic!("timed out waiting for the foxglove line on stderr: {log}");
}

type Ws =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

async fn connect(
    url: &str,
    subprotocol: &str,
) -> Result<Ws, tokio_tungstenite::tungstenite::Error> {
    let mut req = url.into_client_request().expect("request");
    req.headers_mut().insert(
        "sec-websocket-protocol",
        subprotocol.parse().expect("header"),
    );
    tokio_tungstenite::connect_async(req)
        .await
        .map(|(ws, _)| ws)
}

/// The next message, waited for up to 30 s.
async fn next(ws: &mut Ws) -> Message {
    tokio::time::timeout(Duration::from_secs(30), ws.next())
        .await
        .expect("timed out waiting for a message")
        .expect("open")
        .expect("ok")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn foxglove_client_sees_the_channels_and_gets_telemetry_and_logs() {
    let runs = scratch("foxglove_live", "live");
    let mut child = start_sim(&runs);
    let url = foxglove_url(&runs).await;
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");

    // The older subprotocol name alone is not one this server speaks.
    assert!(
        connect(&url, "foxglove.websocket.v1").await.is_err(),
        "foxglove.websocket.v1 alone is refused"
    );

    let mut ws = connect(&url, "foxglove.sdk.v1").await.expect("connects");
    let first = next(&mut ws).await;
    let info: Value = match &first {
        Message::Text(t) => serde_json::from_str(t).expect("json"),
        other => panic!("serverInfo first, got {other:?}"),
    };
    assert_eq!(info["op"], "serverInfo", "{info}");
    assert_eq!(info["name"], "comeback", "{info}");

    // Channels may come in several `advertise` messages.
    let mut channels: Vec<Value> = Vec::new();
    let has = |channels: &[Value], topic: &str| channels.iter().any(|c| c["topic"] == topic);
    while !["/telemetry", "/position/estimate", "/log"]
        .iter()
        .all(|t| has(&channels, t))
    {
        if let Message::Text(t) = next(&mut ws).await {
            let m: Value = serde_json::from_str(&t).expect("json");
            if m["op"] == "advertise" {
                channels.extend(m["channels"].as_array().expect("channels").iter().cloned());
            }
        }
    }
    let by_topic = |topic: &str| {
        channels
            .iter()
            .find(|c| c["topic"] == topic)
            .cloned()
            .expect("advertised")
    };
    let telemetry = by_topic("/telemetry");
    assert_eq!(telemetry["encoding"], "json", "{telemetry}");
    assert_eq!(telemetry["schemaName"], "comeback.Telemetry", "{telemetry}");
    assert_eq!(telemetry["schemaEncoding"], "jsonschema", "{telemetry}");
    let estimate = by_topic("/position/estimate");
    assert_eq!(estimate["schemaName"], "foxglove.LocationFix", "{estimate}");
    let schema: Value =
        serde_json::from_str(estimate["schema"].as_str().expect("inline schema")).expect("json");
    assert!(schema["properties"].get("latitude").is_some(), "{schema}");
    assert_eq!(by_topic("/log")["schemaName"], "foxglove.Log");

    let sub = json!({
        "op": "subscribe",
        "subscriptions": [
            {"id": 7, "channelId": telemetry["id"]},
            {"id": 8, "channelId": by_topic("/log")["id"]}
        ]
    });
    ws.send(Message::Text(sub.to_string().into()))
        .await
        .expect("send");
    // messageData: opcode 0x01, subscription id (u32 LE), log time (u64
    // LE), the message. The run log has a debug `position` record once a
    // mission second, so a log message comes too.
    let (mut telemetry_msg, mut log_msg) = (None, None);
    while telemetry_msg.is_none() || log_msg.is_none() {
        if let Message::Binary(b) = next(&mut ws).await {
            if b.len() > 13 && b[0] == 0x01 {
                let id = u32::from_le_bytes(b[1..5].try_into().expect("4 bytes"));
                let log_time = u64::from_le_bytes(b[5..13].try_into().expect("8 bytes"));
                assert!(log_time > 0, "stamped");
                let v: Value = serde_json::from_slice(&b[13..]).expect("a JSON message");
                match id {
                    7 => telemetry_msg = Some(v),
                    8 => log_msg = Some(v),
                    other => panic!("subscription {other} was never asked for"),
                }
            }
        }
    }
    let t = telemetry_msg.expect("telemetry");
    assert!(t["t"].is_number(), "{t}");
    assert!(t.get("mission_state").is_some(), "{t}");
    let log = log_msg.expect("log");
    assert!(log["message"].is_string(), "{log}");
    assert!(log["level"].is_number(), "{log}");
    assert!(log["timestamp"]["sec"].is_number(), "{log}");

    let _ = child.kill();
    let _ = child.wait();
    let _ = std::fs::remove_dir_all(&runs);
}

fn comeback(args: &[&str], data: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_comeback"))
        .args(args)
        .env("COMEBACK_DATA_DIR", data)
        .current_dir(repo(""))
        .output()
        .expect("comeback runs")
}

#[test]
fn a_non_loopback_foxglove_bind_is_refused_without_allow_remote() {
    let dir = scratch("foxglove_live", "remote");
    let data = dir.join("data");
    let runs = dir.to_str().expect("utf8");
    for args in [
        vec![
            "sim",
            "--bind",
            "127.0.0.1:0",
            "--foxglove-bind",
            "0.0.0.0:0",
        ],
        vec![
            "run",
            "--config",
            "configs/gps_cmps_beacon.toml",
            "--flag",
            "39.79055,-119.97285",
            "--bind",
            "127.0.0.1:0",
            "--foxglove-bind",
            "192.0.2.1:8765",
        ],
    ] {
        let mut args = args;
        args.extend(["--runs-dir", runs]);
        let out = comeback(&args, &data);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("--foxglove-bind"), "names the flag: {err}");
        assert!(err.contains("--foxglove-allow-remote"), "says how: {err}");
        assert!(
            out.stdout.is_empty(),
            "no console is served: {}",
            String::from_utf8_lossy(&out.stdout)
        );
    }
    // The flag means nothing alone.
    let out = comeback(
        &["sim", "--foxglove-allow-remote", "--runs-dir", runs],
        &data,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--foxglove-bind"));
    let _ = std::fs::remove_dir_all(&dir);
}
