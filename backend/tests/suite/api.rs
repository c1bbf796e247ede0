//! The API through `app(state)` without a socket (tower's `oneshot`), and
//! the WebSocket and a live simulated mission over a real loopback socket.

use crate::common::{call, repo, scratch};

use axum::body::Body;
use axum::http::{header, Request, StatusCode};
use backend::live::{self, Live, LiveEnds};
use backend::{app, AppState};
use rover::controller::telemetry::MissionState;
use rover::mission::{MissionCommand, MissionHooks, RunOptions};
use rover::stepper::Stepper;
use serde_json::{json, Value};
use std::path::PathBuf;
use std::time::Duration;

const TOKEN: &str = "test-token-0123456789";

fn state(live: Live, runs_dir: PathBuf) -> AppState {
    AppState::new(TOKEN, live, runs_dir, repo("maps"), None)
}

fn get(path: &str) -> Request<Body> {
    Request::get(path)
        .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
        .body(Body::empty())
        .expect("request")
}

fn json(body: &[u8]) -> Value {
    serde_json::from_slice(body)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(body)))
}

fn error_code(body: &[u8]) -> String {
    json(body)["error"]["code"]
        .as_str()
        .expect("error body")
        .to_string()
}

#[tokio::test]
async fn health_is_open_and_everything_else_needs_the_token() {
    let (live, _ends) = Live::idle();
    let router = app(state(live, scratch("api", "auth")));
    let (s, _, body) = call(
        &router,
        Request::get("/api/health")
            .body(Body::empty())
            .expect("req"),
    )
    .await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(json(&body)["status"], "ok");
    for path in [
        "/api/telemetry",
        "/api/config",
        "/api/runs",
        "/api/maps",
        "/api/ws",
        "/api/nope",
    ] {
        let (s, _, body) = call(
            &router,
            Request::get(path).body(Body::empty()).expect("req"),
        )
        .await;
        assert_eq!(s, StatusCode::UNAUTHORIZED, "{path}");
        assert_eq!(error_code(&body), "unauthorized");
        let wrong = Request::get(path)
            .header(header::AUTHORIZATION, "Bearer nope")
            .body(Body::empty())
            .expect("req");
        assert_eq!(
            call(&router, wrong).await.0,
            StatusCode::UNAUTHORIZED,
            "{path}"
        );
    }
    let post = Request::post("/api/estop")
        .body(Body::empty())
        .expect("req");
    assert_eq!(call(&router, post).await.0, StatusCode::UNAUTHORIZED);
    // The WebSocket upgrade without a token is refused too.
    let upgrade = Request::get("/api/ws")
        .header(header::CONNECTION, "upgrade")
        .header(header::UPGRADE, "websocket")
        .header("sec-websocket-version", "13")
        .header("sec-websocket-key", "dGhlIHNhbXBsZSBub25jZQ==")
        .body(Body::empty())
        .expect("req");
    assert_eq!(call(&router, upgrade).await.0, StatusCode::UNAUTHORIZED);
}

#[tokio::test]
async fn the_url_token_becomes_an_http_only_strict_cookie() {
    let (live, _ends) = Live::idle();
    let router = app(state(live, scratch("api", "cookie")));
    let (s, headers, _) = call(
        &router,
        Request::get(format!("/?token={TOKEN}"))
            .body(Body::empty())
            .expect("req"),
    )
    .await;
    assert_eq!(s, StatusCode::SEE_OTHER);
    let cookie = headers
        .get(header::SET_COOKIE)
        .expect("cookie")
        .to_str()
        .expect("ascii")
        .to_string();
    assert!(
        cookie.contains("HttpOnly") && cookie.contains("SameSite=Strict"),
        "{cookie}"
    );
    let pair = cookie.split(';').next().expect("pair").to_string();
    let with_cookie = Request::get("/api/telemetry")
        .header(header::COOKIE, pair)
        .body(Body::empty())
        .expect("req");
    assert_eq!(call(&router, with_cookie).await.0, StatusCode::OK);
    let (s, _, _) = call(
        &router,
        Request::get("/?token=wrong")
            .body(Body::empty())
            .expect("req"),
    )
    .await;
    assert_eq!(s, StatusCode::UNAUTHORIZED);
    let (s, headers, _) = call(&router, Request::get("/").body(Body::empty()).expect("req")).await;
    assert_eq!(s, StatusCode::OK, "the console page itself is public");
    assert!(headers[header::CONTENT_TYPE]
        .to_str()
        .expect("ascii")
        .starts_with("text/html"));
}

#[tokio::test]
async fn telemetry_has_every_documented_key() {
    let (live, mut ends) = Live::idle();
    // A real snapshot from a real controller: run a few ticks of a mission.
    let scenario =
        rover::sim::Scenario::load(&repo("scenarios/white_lake.toml")).expect("scenario");
    let config =
        rover::controller::config::RoverConfig::load(&repo("configs/gps_cmps_beacon.toml"))
            .expect("config");
    let mut setup = rover::mission::setup_sim(&scenario, &config, 1).expect("setup");
    let sensors = setup.robot.sense(0.0);
    let health = setup.robot.health(0.0);
    let report = setup.controller.tick(&sensors, &health);
    ends.publish(setup.controller.telemetry(
        &report,
        health,
        rover::controller::telemetry::LoopFacts::default(),
    ));
    let router = app(state(live, scratch("api", "telemetry")));
    let (s, _, body) = call(&router, get("/api/telemetry")).await;
    assert_eq!(s, StatusCode::OK);
    let t = json(&body);
    for key in [
        "t",
        "mission_state",
        "active_behavior",
        "preconditions",
        "rover",
        "beacon",
        "planner",
        "behaviors",
        "fused",
        "actuator",
        "devices",
        "distances",
        "estop",
        "map",
        "tick_overruns",
    ] {
        assert!(t.get(key).is_some(), "telemetry lacks {key}: {t}");
    }
    for key in [
        "lat",
        "lon",
        "easting",
        "northing",
        "bearing_deg",
        "speed_mps",
    ] {
        assert!(t["rover"].get(key).is_some(), "rover.{key}");
    }
    for key in ["state", "lat", "lon", "alt_m", "age_s"] {
        assert!(t["beacon"].get(key).is_some(), "beacon.{key}");
    }
    for key in ["path", "status", "age_s"] {
        assert!(t["planner"].get(key).is_some(), "planner.{key}");
    }
    for b in t["behaviors"].as_array().expect("behaviors") {
        for key in [
            "name",
            "active",
            "magnitude",
            "direction_deg",
            "weight",
            "state",
        ] {
            assert!(b.get(key).is_some(), "behaviour {key}: {b}");
        }
    }
    for d in t["devices"].as_array().expect("devices") {
        for key in ["name", "kind", "status", "age_s"] {
            assert!(d.get(key).is_some(), "device {key}: {d}");
        }
        assert!(
            ["ok", "stale", "failed", "absent"].contains(&d["status"].as_str().expect("status"))
        );
    }
    assert_eq!(t["map"]["name"], "white_lake");
    assert_eq!(t["active_behavior"], 1);
    assert!(t["preconditions"]["cansat_acquired"].is_boolean());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mission_commands_reach_the_loop_and_unknown_ones_are_404() {
    let (scenario, config) = white_lake();
    let stepper = Stepper::new();
    let runs = scratch("api", "commands-runs");
    let opts = RunOptions {
        wait_for_start: true,
        ..stepped_options(runs.clone(), &stepper)
    };
    let (live, handle) = live::spawn_sim(scenario, config, opts).expect("spawn");
    let router = app(state(live.clone(), scratch("api", "commands")));
    step(&stepper, 1).await;
    assert_eq!(live.telemetry.borrow().mission_state, MissionState::Ready);
    // Each command, posted between two ticks, shows in the telemetry of
    // the very next tick.
    type Check = fn(&rover::controller::telemetry::Telemetry) -> bool;
    let steps: [(&str, &str, Check); 5] = [
        ("/api/mission/start", "running", |t| {
            t.mission_state == MissionState::Running
        }),
        ("/api/mission/pause", "paused", |t| {
            t.mission_state == MissionState::Paused
        }),
        ("/api/mission/resume", "running again", |t| {
            t.mission_state == MissionState::Running
        }),
        ("/api/estop", "E-STOP latched", |t| {
            t.estop && t.actuator.speed == 0.0
        }),
        ("/api/estop/clear", "E-STOP cleared", |t| !t.estop),
    ];
    for (path, what, check) in steps {
        let req = Request::post(path)
            .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
            .body(Body::empty())
            .expect("req");
        let (s, _, _) = call(&router, req).await;
        assert_eq!(s, StatusCode::ACCEPTED, "{path}");
        let tick = step(&stepper, 1).await;
        let t = live.telemetry.borrow().clone();
        assert!(check(&t), "{path}: not {what} at tick {tick}: {t:?}");
    }
    let req = Request::post("/api/mission/abort")
        .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
        .body(Body::empty())
        .expect("req");
    assert_eq!(call(&router, req).await.0, StatusCode::ACCEPTED);
    let tick = step(&stepper, 1).await;
    let _ = tokio::task::spawn_blocking(move || handle.join()).await;
    let summary = live.run.borrow().summary.clone().expect("finished");
    assert_eq!(
        (summary.outcome, summary.reason),
        (
            rover::controller::outcome::Outcome::Aborted,
            rover::controller::outcome::Reason::Operator
        )
    );
    assert_eq!(summary.ticks, tick, "aborted on the tick after the POST");
    // The run log names each turning point in its `event` field.
    let log =
        std::fs::read_to_string(runs.join(&summary.run_id).join("log.jsonl")).expect("run log");
    let events: Vec<String> = log
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter_map(|r| r["event"].as_str().map(String::from))
        .collect();
    for event in [
        "run_started",
        "estop_latched",
        "estop_cleared",
        "mission_ended",
        "run_ended",
    ] {
        assert!(
            events.iter().any(|e| e == event),
            "no {event} in {events:?}"
        );
    }

    let req = Request::post("/api/mission/launch")
        .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
        .body(Body::empty())
        .expect("req");
    let (s, _, body) = call(&router, req).await;
    assert_eq!(
        (s, error_code(&body)),
        (StatusCode::NOT_FOUND, "not_found".into())
    );
    let (s, _, body) = call(&router, get("/api/no/such/route")).await;
    assert_eq!(
        (s, error_code(&body)),
        (StatusCode::NOT_FOUND, "not_found".into())
    );
}

#[tokio::test]
async fn run_logs_download_whole_or_by_range_and_bad_names_are_refused() {
    let runs = scratch("api", "runs");
    std::fs::create_dir_all(runs.join("r1")).expect("run dir");
    let text: String = (0..100)
        .map(|i| format!("{{\"t\":{i},\"msg\":\"line {i}\"}}\n"))
        .collect();
    std::fs::write(runs.join("r1/log.jsonl"), &text).expect("log");
    let (live, _ends) = Live::idle();
    let router = app(state(live, runs));
    let (s, _, body) = call(&router, get("/api/runs")).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(json(&body)["runs"][0]["id"], "r1");
    let (s, _, body) = call(&router, get("/api/runs/r1/log.jsonl")).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(body, text.as_bytes());
    // Resume an interrupted download from byte 100.
    let req = Request::get("/api/runs/r1/log.jsonl")
        .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
        .header(header::RANGE, "bytes=100-")
        .body(Body::empty())
        .expect("req");
    let (s, headers, body) = call(&router, req).await;
    assert_eq!(s, StatusCode::PARTIAL_CONTENT);
    assert_eq!(body, &text.as_bytes()[100..]);
    assert!(headers[header::CONTENT_RANGE]
        .to_str()
        .expect("ascii")
        .starts_with("bytes 100-"));
    // RFC 9110: a suffix longer than the file, or a last byte past its end,
    // is the whole file (the console's log catch-up asks for the last 2 MiB).
    let len = text.len();
    for (range, from) in [
        ("bytes=-5000000".to_string(), 0),
        (format!("bytes=10-{}", len * 2), 10),
    ] {
        let req = Request::get("/api/runs/r1/log.jsonl")
            .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
            .header(header::RANGE, &range)
            .body(Body::empty())
            .expect("req");
        let (s, headers, body) = call(&router, req).await;
        assert_eq!(s, StatusCode::PARTIAL_CONTENT, "{range}");
        assert_eq!(body, &text.as_bytes()[from..], "{range}");
        assert_eq!(
            headers[header::CONTENT_RANGE],
            format!("bytes {from}-{}/{len}", len - 1),
            "{range}"
        );
    }
    let (s, _, body) = call(&router, get("/api/runs/nope/log.jsonl")).await;
    assert_eq!(
        (s, error_code(&body)),
        (StatusCode::NOT_FOUND, "not_found".into())
    );
    for bad in [
        "/api/runs/..%2F..%2Fetc/log.jsonl",
        "/api/runs/a.b/log.jsonl",
        "/api/maps/..%2Fsecret",
        "/api/maps/white%20lake",
    ] {
        let (s, _, body) = call(&router, get(bad)).await;
        assert_eq!(s, StatusCode::BAD_REQUEST, "{bad}");
        assert_eq!(error_code(&body), "bad_request");
    }
}

/// A console catching up with a run asks its telemetry window for a bounded
/// `every`: the runs list gives the record's tick rate, and which run is
/// this server's own (going on or just ended).
#[tokio::test]
async fn runs_list_gives_the_tick_rate_and_the_current_run() {
    let runs = scratch("api", "runs-tick");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_comeback"))
        .args(["sim", "--headless", "--json", "--scenario"])
        .arg(repo("scenarios/short_game.toml"))
        .arg("--runs-dir")
        .arg(&runs)
        .current_dir(repo(""))
        .env("COMEBACK_DATA_DIR", scratch("api", "runs-tick-data"))
        .output()
        .expect("comeback runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let summary: Value = serde_json::from_str(stdout.trim())
        .unwrap_or_else(|e| panic!("{e}: {stdout} / {}", String::from_utf8_lossy(&out.stderr)));
    let id = summary["run_id"].as_str().expect("run_id").to_string();
    // A run from before records: no tick rate.
    std::fs::create_dir_all(runs.join("old")).expect("run dir");
    std::fs::write(runs.join("old/log.jsonl"), "{\"t\":0,\"msg\":\"x\"}\n").expect("log");

    let (live, ends) = Live::idle();
    ends.run.send_modify(|r| r.id = Some(id.clone()));
    let router = app(state(live, runs));
    let (s, _, body) = call(&router, get("/api/runs")).await;
    assert_eq!(s, StatusCode::OK);
    let list = json(&body)["runs"].as_array().expect("runs").clone();
    let run = list
        .iter()
        .find(|r| r["id"] == id.as_str())
        .expect("the run");
    assert_eq!(run["tick_hz"], 10.0, "{run}");
    assert_eq!(run["current"], true, "{run}");
    assert_eq!(run["live"], false, "ended: it has its summary");
    let old = list.iter().find(|r| r["id"] == "old").expect("the old run");
    assert_eq!(old["tick_hz"], Value::Null);
    assert_eq!(old["current"], false);

    // every = tick_hz / 2: two snapshots a mission second.
    let (s, _, body) = call(&router, get(&format!("/api/runs/{id}/telemetry?every=5"))).await;
    assert_eq!(s, StatusCode::OK);
    let w = json(&body);
    let t: Vec<f64> = w["telemetry"]
        .as_array()
        .expect("telemetry")
        .iter()
        .map(|v| v["t"].as_f64().expect("t"))
        .collect();
    assert!(t.len() > 10, "{} snapshots", t.len());
    for pair in t.windows(2) {
        assert!((pair[1] - pair[0] - 0.5).abs() < 1e-6, "{pair:?}");
    }
}

#[tokio::test]
async fn maps_are_listed_and_served() {
    let (live, _ends) = Live::idle();
    let router = app(state(live, scratch("api", "maps")));
    let (s, _, body) = call(&router, get("/api/maps")).await;
    assert_eq!(s, StatusCode::OK);
    let maps = json(&body);
    let white = maps["maps"]
        .as_array()
        .expect("list")
        .iter()
        .find(|m| m["name"] == "white_lake")
        .expect("white_lake");
    assert_eq!(white["valid"], true);
    assert_eq!(white["cell_m"], 70.0);
    let (s, _, body) = call(&router, get("/api/maps/white_lake")).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(json(&body)["format_version"], 1);
    let (s, _, body) = call(&router, get("/api/maps/atlantis")).await;
    assert_eq!(
        (s, error_code(&body)),
        (StatusCode::NOT_FOUND, "not_found".into())
    );
}

/// A served mission on a loopback socket, for the WebSocket and the
/// e-stop latch end to end.
async fn serve_live(label: &str, live: Live) -> String {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let router = app(state(live, scratch("api", label)));
    tokio::spawn(async move {
        let _ = axum::serve(listener, router).await;
    });
    format!("{addr}")
}

/// Opens `/api/ws` at `addr` with the operator's token.
fn connect_ws(
    addr: &str,
) -> impl std::future::Future<
    Output = Result<
        (
            tokio_tungstenite::WebSocketStream<
                tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>,
            >,
            tokio_tungstenite::tungstenite::handshake::client::Response,
        ),
        tokio_tungstenite::tungstenite::Error,
    >,
> {
    use tokio_tungstenite::tungstenite::client::IntoClientRequest;
    let mut req = format!("ws://{addr}/api/ws")
        .into_client_request()
        .expect("request");
    req.headers_mut().insert(
        "authorization",
        format!("Bearer {TOKEN}").parse().expect("header"),
    );
    tokio_tungstenite::connect_async(req)
}

async fn next_json<S>(ws: &mut S) -> Value
where
    S: futures_util::Stream<
            Item = Result<
                tokio_tungstenite::tungstenite::Message,
                tokio_tungstenite::tungstenite::Error,
            >,
        > + Unpin,
{
    use futures_util::StreamExt;
    loop {
        let msg = tokio::time::timeout(Duration::from_secs(10), ws.next())
            .await
            .expect("timed out waiting for a message")
            .expect("open")
            .expect("ok");
        if let tokio_tungstenite::tungstenite::Message::Text(t) = msg {
            return serde_json::from_str(&t).expect("json");
        }
    }
}

/// A mission on the stepped clock: it runs a tick only when `stepper`
/// grants one.
fn stepped_options(runs: PathBuf, stepper: &Stepper) -> RunOptions {
    RunOptions {
        runs_dir: runs,
        stepper: Some(stepper.clone()),
        ..RunOptions::default()
    }
}

/// The mission time of the last of `ticks` ticks (white_lake's configs tick
/// at 10 Hz).
fn mission_time(ticks: u64) -> f64 {
    (ticks - 1) as f64 * 0.1
}

fn is_time(t: &Value, want: f64) -> bool {
    t.as_f64().is_some_and(|t| (t - want).abs() < 1e-6)
}

/// Runs `n` more ticks and returns how many the loop has finished (the
/// wait blocks, so it runs off the async workers).
async fn step(stepper: &Stepper, n: u64) -> u64 {
    let s = stepper.clone();
    tokio::task::spawn_blocking(move || s.step(n, Duration::from_secs(60)))
        .await
        .expect("join")
        .unwrap_or_else(|e| panic!("{e}"))
}

fn white_lake() -> (rover::sim::Scenario, rover::controller::config::RoverConfig) {
    (
        rover::sim::Scenario::load(&repo("scenarios/white_lake.toml")).expect("scenario"),
        rover::controller::config::RoverConfig::load(&repo("configs/gps_cmps_beacon.toml"))
            .expect("config"),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn websocket_streams_telemetry_and_filters_logs_by_subscription() {
    use futures_util::{SinkExt, StreamExt};
    let (scenario, config) = white_lake();
    let stepper = Stepper::new();
    let (live, handle) = live::spawn_sim(
        scenario,
        config,
        stepped_options(scratch("api", "ws-runs"), &stepper),
    )
    .expect("spawn");
    let addr = serve_live("ws", live.clone()).await;
    let connect = || connect_ws(&addr);
    let (mut ws, _) = connect().await.expect("connects");
    // A viewer that asks for every record and then never reads a byte.
    let (mut stalled, _) = connect().await.expect("connects");
    let all = r#"{"type":"subscribe","logs":{"components":[],"level":"trace"}}"#;
    stalled
        .send(tokio_tungstenite::tungstenite::Message::Text(all.into()))
        .await
        .expect("send");
    // Telemetry comes unasked: after each tick, that tick's snapshot
    // reaches the viewer (the newest one always does).
    for _ in 0..6 {
        let tick = step(&stepper, 1).await;
        let want = mission_time(tick);
        loop {
            let m = next_json(&mut ws).await;
            assert_ne!(m["type"], "log", "no log records before subscribing");
            if m["type"] == "telemetry" && is_time(&m["data"]["t"], want) {
                assert!(m["data"].get("mission_state").is_some());
                break;
            }
        }
    }
    // The loop runs every tick it is given while one viewer never reads:
    // 300 ticks (30 s of mission time) go by, and the reading viewer gets
    // the last tick's snapshot.
    let tick = step(&stepper, 300).await;
    let last = mission_time(tick);
    assert!(
        is_time(&json!(live.telemetry.borrow().t), last),
        "the loop kept pace with the stepped clock"
    );
    loop {
        let m = next_json(&mut ws).await;
        assert_ne!(m["type"], "log", "no log records before subscribing");
        if m["type"] == "telemetry" && is_time(&m["data"]["t"], last) {
            break;
        }
    }
    let sub = r#"{"type":"subscribe","logs":{"components":["controller"],"level":"debug"}}"#;
    ws.send(tokio_tungstenite::tungstenite::Message::Text(sub.into()))
        .await
        .expect("send");
    loop {
        let m = next_json(&mut ws).await;
        if m["type"] == "event" && m["data"]["msg"] == "subscribed" {
            break;
        }
    }
    // Controller records come after subscribing, and only those: ten ticks
    // at a time, reading whatever arrived in between.
    let mut logs = 0;
    let mut ticks = tick;
    while logs < 5 {
        assert!(
            ticks < tick + 3000,
            "{logs} controller records in {} ticks after subscribing",
            ticks - tick
        );
        ticks = step(&stepper, 10).await;
        while let Ok(Some(msg)) = tokio::time::timeout(Duration::from_millis(200), ws.next()).await
        {
            if let tokio_tungstenite::tungstenite::Message::Text(text) = msg.expect("open") {
                let m: Value = serde_json::from_str(&text).expect("json");
                if m["type"] == "log" {
                    assert_eq!(m["data"]["component"], "controller", "{m}");
                    logs += 1;
                }
            }
        }
    }
    live.command(MissionCommand::Abort);
    stepper.release();
    let _ = tokio::task::spawn_blocking(move || handle.join()).await;
    drop(stalled);
}

/// The console's E-STOP goes over its open WebSocket as well as by POST:
/// the socket is past the HTTP server's connection caps.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_estop_over_the_websocket_reaches_the_loop_and_is_answered() {
    use futures_util::SinkExt;
    use tokio_tungstenite::tungstenite::Message;
    let (live, ends) = Live::idle();
    let addr = serve_live("ws-estop", live).await;
    let (mut ws, _) = connect_ws(&addr).await.expect("connects");
    ws.send(Message::Text(r#"{"type":"estop"}"#.into()))
        .await
        .expect("send");
    let answer = loop {
        let m = next_json(&mut ws).await;
        if m["type"] == "estop" {
            break m;
        }
    };
    assert_eq!(answer["data"], json!({ "queued": "estop" }), "{answer}");
    assert_eq!(
        format!("{:?}", ends.commands.try_recv().expect("a command")),
        "Estop"
    );
    // Anything else with it is not understood, and nothing is sent on.
    ws.send(Message::Text(r#"{"type":"estop","force":true}"#.into()))
        .await
        .expect("send");
    let refused = loop {
        let m = next_json(&mut ws).await;
        if m["type"] == "event" && m["data"]["msg"] == "message not understood" {
            break m;
        }
        assert_ne!(m["type"], "estop", "{m}");
    };
    assert!(
        refused["data"]["error"]
            .as_str()
            .is_some_and(|e| e.contains("force")),
        "{refused}"
    );
    assert!(ends.commands.try_recv().is_err(), "no second command");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn estop_latches_in_telemetry_until_cleared() {
    let (scenario, config) = white_lake();
    let stepper = Stepper::new();
    let (live, handle) = live::spawn_sim(
        scenario,
        config,
        stepped_options(scratch("api", "estop-runs"), &stepper),
    )
    .expect("spawn");
    step(&stepper, 20).await;
    assert!(live.telemetry.borrow().t > 1.0, "the mission runs");
    assert!(live.command(MissionCommand::Estop));
    step(&stepper, 1).await;
    let t = live.telemetry.borrow().clone();
    assert!(
        t.estop && t.actuator.speed == 0.0,
        "latched on the next tick: the rover is told to stop: {t:?}"
    );
    // Three seconds of mission time later, still latched.
    step(&stepper, 30).await;
    let t = live.telemetry.borrow().clone();
    assert!(t.estop && t.actuator.speed == 0.0, "still latched: {t:?}");
    assert!(live.command(MissionCommand::EstopClear));
    step(&stepper, 1).await;
    let t = live.telemetry.borrow().clone();
    assert!(!t.estop, "cleared on the next tick");
    // Clearing never restarts motion: paused, still told to stop, until Resume.
    assert_eq!(t.mission_state, MissionState::Paused);
    step(&stepper, 30).await;
    let t = live.telemetry.borrow().clone();
    assert_eq!(
        (t.mission_state.name(), t.actuator.speed),
        ("paused", 0.0),
        "three seconds after the clear, still paused and stopped"
    );
    assert!(live.command(MissionCommand::Resume));
    step(&stepper, 1).await;
    assert_ne!(
        live.telemetry.borrow().mission_state,
        MissionState::Paused,
        "resumed"
    );
    live.command(MissionCommand::Abort);
    stepper.release();
    let _ = tokio::task::spawn_blocking(move || handle.join()).await;
    let summary = live.run.borrow().summary.clone().expect("finished");
    assert_eq!(
        summary.outcome,
        rover::controller::outcome::Outcome::Aborted
    );
}

#[allow(dead_code)]
fn _assert_hooks(_: &LiveEnds) {}

#[tokio::test]
async fn command_bodies_are_checked_400_413_422() {
    let (live, ends) = Live::idle();
    let router = app(state(live, scratch("api", "bodies")));
    let post = |body: Vec<u8>| {
        Request::post("/api/estop")
            .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
            .header(header::CONTENT_TYPE, "application/json")
            .body(Body::from(body))
            .expect("req")
    };
    let (s, _, body) = call(&router, post(b"{\"note\": \"dog on the playa\"}".to_vec())).await;
    assert_eq!(
        s,
        StatusCode::ACCEPTED,
        "{}",
        String::from_utf8_lossy(&body)
    );
    assert_eq!(
        format!("{:?}", ends.commands.try_recv().expect("note")),
        "Note(\"estop: dog on the playa\")"
    );
    assert_eq!(
        format!("{:?}", ends.commands.try_recv().expect("estop")),
        "Estop"
    );

    let (s, _, body) = call(&router, post(b"{\"note\": ".to_vec())).await;
    assert_eq!(
        (s, error_code(&body)),
        (StatusCode::BAD_REQUEST, "bad_request".into())
    );
    let (s, _, body) = call(&router, post(b"{\"nope\": 1}".to_vec())).await;
    assert_eq!(s, StatusCode::BAD_REQUEST);
    assert_eq!(json(&body)["error"]["field"], "nope");
    let (s, _, body) = call(&router, post(b"{\"note\": 7}".to_vec())).await;
    assert_eq!(
        s,
        StatusCode::BAD_REQUEST,
        "wrong type: {}",
        String::from_utf8_lossy(&body)
    );
    let long = format!("{{\"note\": \"{}\"}}", "x".repeat(501));
    let (s, _, body) = call(&router, post(long.into_bytes())).await;
    assert_eq!(
        (s, error_code(&body)),
        (StatusCode::UNPROCESSABLE_ENTITY, "invalid".into())
    );
    assert_eq!(json(&body)["error"]["field"], "note");
    let (s, _, body) = call(&router, post(vec![b' '; 2 << 20])).await;
    assert_eq!(
        (s, error_code(&body)),
        (StatusCode::PAYLOAD_TOO_LARGE, "too_large".into())
    );
    assert!(
        ends.commands.try_recv().is_err(),
        "refused bodies send nothing"
    );

    // After the mission ended, commands are a conflict.
    ends.run
        .send_modify(|r| r.summary = Some(std::sync::Arc::new(finished_summary())));
    let (s, _, body) = call(&router, post(Vec::new())).await;
    assert_eq!(
        (s, error_code(&body)),
        (StatusCode::CONFLICT, "conflict".into())
    );
}

fn finished_summary() -> rover::mission::Summary {
    let scenario =
        rover::sim::Scenario::load(&repo("scenarios/white_lake.toml")).expect("scenario");
    let config =
        rover::controller::config::RoverConfig::load(&repo("configs/gps_cmps_beacon.toml"))
            .expect("config");
    let mut cfg = config.clone();
    cfg.tasks.behaviors = Some(vec![3]);
    let opts = RunOptions {
        runs_dir: scratch("api", "summary-runs"),
        ..RunOptions::default()
    };
    rover::mission::run_sim(&scenario, &cfg, &opts).expect("runs")
}
