//! A served mission live in Foxglove (`--foxglove-bind`): a client speaking
//! the Foxglove WebSocket protocol (subprotocol `foxglove.sdk.v1`) is told
//! the server and every channel of the run record, subscribes to each and
//! gets messages that conform to the schema each declares (the camera's a
//! JPEG), stamped with the record's log times; a non-loopback address is
//! refused without `--foxglove-allow-remote`.

use crate::common::{repo, scratch};
use futures_util::{SinkExt, StreamExt};
use serde_json::{json, Value};
use std::path::Path;
use std::process::Command;
use std::time::Duration;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::Message;

const TOKEN: &str = "foxglove-live-test-token";

/// `comeback sim` with the console and the Foxglove server on free ports,
/// at 10x; its stdout goes to `runs/stdout.log`, its stderr to
/// `runs/stderr.log`.
fn start_sim(runs: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_comeback"))
        .env("COMEBACK_DATA_DIR", runs.join("data"))
        .args([
            "sim",
            "--bind",
            "127.0.0.1:0",
            "--foxglove-bind",
            "127.0.0.1:0",
            "--speed",
            "10",
            "--token",
            TOKEN,
        ])
        .args(["--runs-dir", runs.to_str().expect("utf8")])
        .current_dir(repo(""))
        .stdout(std::fs::File::create(runs.join("stdout.log")).expect("stdout file"))
        .stderr(std::fs::File::create(runs.join("stderr.log")).expect("stderr file"))
        .spawn()
        .expect("starts")
}

/// The console's `HOST:PORT` from its `console:` line on stdout.
async fn console_addr(runs: &Path) -> String {
    for _ in 0..600 {
        let out = std::fs::read_to_string(runs.join("stdout.log")).unwrap_or_default();
        if let Some(line) = out.lines().find(|l| l.starts_with("console: http://")) {
            let rest = &line["console: http://".len()..];
            return rest.split('/').next().expect("host:port").to_string();
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    panic!("timed out waiting for the console line on stdout");
}

/// `POST /api/mission/abort` with the operator's token, over a plain socket.
async fn abort(addr: &str) {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let mut s = tokio::net::TcpStream::connect(addr).await.expect("console");
    let req = format!(
        "POST /api/mission/abort HTTP/1.1\r\nHost: {addr}\r\nAuthorization: Bearer {TOKEN}\r\n\
         Content-Length: 0\r\nConnection: close\r\n\r\n"
    );
    s.write_all(req.as_bytes()).await.expect("send");
    let mut answer = Vec::new();
    let _ = s.read_to_end(&mut answer).await;
    let answer = String::from_utf8_lossy(&answer);
    assert!(answer.starts_with("HTTP/1.1 2"), "abort accepted: {answer}");
}

/// Whether `v` conforms to the JSON schema `schema` as far as our schemas
/// use it: `type`, `properties` (each one present), `oneOf` of `const`s,
/// `minItems`/`maxItems`, `minimum`/`maximum`.
fn conforms(v: &Value, schema: &Value, at: &str) -> Result<(), String> {
    if let Some(ty) = schema.get("type").and_then(Value::as_str) {
        let ok = match ty {
            "object" => v.is_object(),
            "array" => v.is_array(),
            "string" => v.is_string(),
            "number" => v.is_number(),
            "integer" => v.is_i64() || v.is_u64(),
            "boolean" => v.is_boolean(),
            "null" => v.is_null(),
            other => return Err(format!("{at}: unknown type {other:?} in the schema")),
        };
        if !ok {
            return Err(format!("{at}: {v} is not of type {ty}"));
        }
    }
    if let Some(options) = schema.get("oneOf").and_then(Value::as_array) {
        if !options.iter().any(|o| o.get("const") == Some(v)) {
            return Err(format!("{at}: {v} is none of {options:?}"));
        }
    }
    if let Some(items) = v.as_array() {
        let len = items.len() as u64;
        if schema["minItems"].as_u64().is_some_and(|m| len < m)
            || schema["maxItems"].as_u64().is_some_and(|m| len > m)
        {
            return Err(format!("{at}: {len} items, outside the schema's bounds"));
        }
    }
    if let Some(x) = v.as_f64() {
        if schema["minimum"].as_f64().is_some_and(|m| x < m)
            || schema["maximum"].as_f64().is_some_and(|m| x > m)
        {
            return Err(format!("{at}: {x} is outside the schema's bounds"));
        }
    }
    if let Some(props) = schema.get("properties").and_then(Value::as_object) {
        let obj = v.as_object().ok_or(format!("{at}: not an object"))?;
        for (k, sub) in props {
            let x = obj.get(k).ok_or(format!("{at}.{k}: missing"))?;
            conforms(x, sub, &format!("{at}.{k}"))?;
        }
    }
    Ok(())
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

/// Every channel the record has (docs/runs.md).
const TOPICS: [&str; 10] = [
    "/controller/input",
    "/controller/output",
    "/telemetry",
    "/log",
    "/camera/jpeg",
    "/position/estimate",
    "/position/gps",
    "/position/beacon",
    "/position/sim_truth",
    "/summary",
];

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn foxglove_client_gets_every_record_channel_as_its_schema_says() {
    let runs = scratch("foxglove_live", "live");
    let mut child = start_sim(&runs);
    let url = foxglove_url(&runs).await;
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");
    let console = console_addr(&runs).await;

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
    while !TOPICS.iter().all(|t| has(&channels, t)) {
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
    // The record's schema names (rover::record::sink).
    for (topic, schema) in [
        ("/controller/input", "comeback.ControllerInput"),
        ("/controller/output", "comeback.ControllerOutput"),
        ("/telemetry", "comeback.Telemetry"),
        ("/log", "foxglove.Log"),
        ("/camera/jpeg", "foxglove.CompressedImage"),
        ("/position/estimate", "foxglove.LocationFix"),
        ("/position/gps", "foxglove.LocationFix"),
        ("/position/beacon", "foxglove.LocationFix"),
        ("/position/sim_truth", "foxglove.LocationFix"),
        ("/summary", "comeback.Summary"),
    ] {
        let c = by_topic(topic);
        assert_eq!(c["encoding"], "json", "{c}");
        assert_eq!(c["schemaName"], schema, "{c}");
        assert_eq!(c["schemaEncoding"], "jsonschema", "{c}");
    }
    let schemas: Vec<Value> = TOPICS
        .iter()
        .map(|t| {
            serde_json::from_str(by_topic(t)["schema"].as_str().expect("inline")).expect("json")
        })
        .collect();

    // Subscription i + 1 is TOPICS[i].
    let subscriptions: Vec<Value> = TOPICS
        .iter()
        .enumerate()
        .map(|(i, t)| json!({"id": i + 1, "channelId": by_topic(t)["id"]}))
        .collect();
    let sub = json!({"op": "subscribe", "subscriptions": subscriptions});
    ws.send(Message::Text(sub.to_string().into()))
        .await
        .expect("send");

    // messageData: opcode 0x01, subscription id (u32 LE), log time (u64
    // LE), the message. The run log has a debug `position` record once a
    // mission second, so a log message comes too; the summary comes once
    // the mission is aborted, after everything else has been seen.
    let mut got: Vec<Option<(u64, Value)>> = vec![None; TOPICS.len()];
    let mut aborted = false;
    let deadline = tokio::time::Instant::now() + Duration::from_secs(240);
    while got.iter().any(Option::is_none) {
        assert!(
            tokio::time::Instant::now() < deadline,
            "timed out waiting for {:?}",
            TOPICS
                .iter()
                .zip(&got)
                .filter(|(_, g)| g.is_none())
                .map(|(t, _)| t)
                .collect::<Vec<_>>()
        );
        if !aborted && got[..TOPICS.len() - 1].iter().all(Option::is_some) {
            abort(&console).await;
            aborted = true;
        }
        let Message::Binary(b) = next(&mut ws).await else {
            continue;
        };
        if b.len() <= 13 || b[0] != 0x01 {
            continue;
        }
        let id = u32::from_le_bytes(b[1..5].try_into().expect("4 bytes")) as usize;
        let log_time = u64::from_le_bytes(b[5..13].try_into().expect("8 bytes"));
        assert!(
            (1..=TOPICS.len()).contains(&id),
            "subscription {id} was never asked for"
        );
        let topic = TOPICS[id - 1];
        let v: Value = serde_json::from_slice(&b[13..])
            .unwrap_or_else(|e| panic!("{topic}: not a JSON message: {e}"));
        if let Err(e) = conforms(&v, &schemas[id - 1], topic) {
            panic!("{topic}: the message does not conform to its schema: {e}");
        }
        got[id - 1].get_or_insert((log_time, v));
    }
    let got: Vec<(u64, Value)> = got.into_iter().map(|g| g.expect("got")).collect();
    let msg = |topic: &str| &got[TOPICS.iter().position(|t| *t == topic).expect("topic")];

    let (_, jpeg) = msg("/camera/jpeg");
    assert_eq!(jpeg["format"], "jpeg", "{jpeg}");
    use base64::Engine;
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(jpeg["data"].as_str().expect("data"))
        .expect("base64");
    assert!(
        bytes.starts_with(&[0xFF, 0xD8]),
        "a JPEG: {:02X?}",
        &bytes[..4.min(bytes.len())]
    );
    let (_, log) = msg("/log");
    assert!(log["message"].is_string(), "{log}");
    let (_, input) = msg("/controller/input");
    let (_, output) = msg("/controller/output");
    assert!(input["sensors"]["now"].is_number(), "{input}");
    assert!(output["drive"].is_object(), "{output}");

    // The live log times are the record's: its start plus mission time.
    let (_, summary) = msg("/summary");
    let run_id = summary["run_id"].as_str().expect("run id");
    let record =
        rover::record::reader::RunRecord::open(&runs.join(run_id).join("run.mcap"), Some(&[]))
            .expect("the run's record");
    let start = record.mission.expect("mission").start_unix_ns;
    let at = |topic: &str, t: f64| {
        let (log_time, _) = msg(topic);
        assert_eq!(
            *log_time,
            rover::record::log_time_ns(start, t),
            "{topic}: log time {log_time} for mission time {t} (record start {start})"
        );
    };
    at("/telemetry", msg("/telemetry").1["t"].as_f64().expect("t"));
    at("/controller/input", input["t"].as_f64().expect("t"));
    at("/summary", summary["mission_time_s"].as_f64().expect("t"));
    let stamp = &jpeg["timestamp"];
    let stamped =
        stamp["sec"].as_u64().expect("sec") * 1_000_000_000 + stamp["nsec"].as_u64().expect("nsec");
    assert_eq!(
        stamped,
        msg("/camera/jpeg").0,
        "the frame's stamp is its log time"
    );
    assert!(stamped >= start, "the frame is on the run's timeline");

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
