//! Fan-out benchmark: the same 10 Hz real-time simulated mission (same
//! scenario, same seed) run twice behind the server, once with no viewers
//! and once with 100 WebSocket viewers (one of which never reads), and
//! measured over the same window of mission time, so both windows see the
//! same mission phase. Prints one JSON line: `tick_p99_ms_no_clients`,
//! `tick_p99_ms_100_clients`, `ratio` (goal <= 1.1: viewers must not slow
//! the control tick), `overruns_no_clients` and `overruns_100_clients`
//! (ticks longer than their period, in each window), `latency_p99_ms`
//! (publish to delivery at the reading viewers; goal < 20) and
//! `peak_rss_mb` (goal < 64).
//!
//! `cargo run --release -p backend --example bench_fanout [-- SECONDS]`

use backend::live;
use backend::{app, AppState};
use futures_util::StreamExt;
use rover::controller::config::RoverConfig;
use rover::mission::{MissionCommand, RunOptions};
use rover::sim::Scenario;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{SystemTime, UNIX_EPOCH};
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::Message;

const TOKEN: &str = "bench-token-000000";

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(path)
}

fn p99(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 * 0.99).ceil() as usize).min(v.len()) - 1]
}

fn p50(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn now_ms() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64() * 1e3)
}

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .map(String::from)
        })
        .and_then(|l| {
            l.split_whitespace()
                .nth(1)
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// Mission time at which the measured window starts: the viewers (in the
/// run that has them) are connected and settled by then.
const WINDOW_START_S: f64 = 5.0;

/// One tick as telemetry showed it.
#[derive(Debug, Clone, Copy)]
struct Sample {
    t: f64,
    tick_ms: f64,
    overruns: u64,
}

/// Every published snapshot until mission time `end`.
async fn samples_until(live: &live::Live, end: f64) -> Vec<Sample> {
    let mut rx = live.telemetry.clone();
    let mut out = Vec::new();
    while rx.changed().await.is_ok() {
        let t = rx.borrow_and_update().clone();
        out.push(Sample {
            t: t.t,
            tick_ms: t.last_tick_ms,
            overruns: t.tick_overruns,
        });
        if t.t >= end {
            break;
        }
    }
    out
}

/// What one run measured over the window `[start, end)` of mission time.
struct Window {
    ticks: usize,
    tick_ms: Vec<f64>,
    overruns: u64,
    latency_ms: Vec<f64>,
}

fn window(samples: &[Sample], start: f64, end: f64, latency_ms: Vec<f64>) -> Window {
    let inside: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.t >= start && s.t < end)
        .collect();
    let before = samples
        .iter()
        .rfind(|s| s.t < start)
        .map_or(0, |s| s.overruns);
    let after = inside.last().map_or(before, |s| s.overruns);
    Window {
        ticks: inside.len(),
        tick_ms: inside.iter().map(|s| s.tick_ms).collect(),
        overruns: after - before,
        latency_ms,
    }
}

/// One run: the mission from its start, served, with `viewers` WebSocket
/// viewers connected at once (the first never reads), measured until the
/// window ends.
async fn run(viewers: usize, secs: f64) -> Window {
    let scenario = Scenario::load(&repo("scenarios/white_lake.toml")).expect("scenario");
    let config = RoverConfig::load(&repo("configs/gps_cmps_beacon.toml")).expect("config");
    let runs = std::env::temp_dir().join(format!(
        "comeback-bench-fanout-{}-{viewers}",
        std::process::id()
    ));
    let opts = RunOptions {
        runs_dir: runs.clone(),
        pace: Some(1.0),
        ..RunOptions::default()
    };
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let (live, handle) = live::spawn_sim(scenario, config, opts).expect("mission thread");
    let end = WINDOW_START_S + secs;
    let collector = {
        let live = live.clone();
        tokio::spawn(async move { samples_until(&live, end).await })
    };
    let state = AppState::new(TOKEN, live.clone(), runs.clone(), repo("maps"), None);
    tokio::spawn(async move {
        let _ = axum::serve(listener, app(state)).await;
    });
    let latencies = Arc::new(Mutex::new(Vec::new()));
    let mut sockets = Vec::new();
    for i in 0..viewers {
        let mut req = format!("ws://{addr}/api/ws")
            .into_client_request()
            .expect("request");
        req.headers_mut().insert(
            "authorization",
            format!("Bearer {TOKEN}").parse().expect("header"),
        );
        let (ws, _) = tokio_tungstenite::connect_async(req)
            .await
            .expect("connect");
        if i == 0 {
            // The viewer that never reads: kept open, never polled.
            sockets.push(ws);
            continue;
        }
        let latencies = latencies.clone();
        tokio::spawn(async move {
            let (_tx, mut rx) = ws.split();
            while let Some(Ok(msg)) = rx.next().await {
                if let Message::Text(text) = msg {
                    let received = now_ms();
                    if let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) {
                        if let (Some(sent), Some(t)) = (
                            v["data"]["published_unix_ms"].as_f64(),
                            v["data"]["t"].as_f64(),
                        ) {
                            latencies.lock().expect("lock").push((t, received - sent));
                        }
                    }
                }
            }
        });
    }
    let samples = collector.await.expect("collector");
    live.command(MissionCommand::Abort);
    let _ = tokio::task::spawn_blocking(move || handle.join()).await;
    drop(sockets);
    let _ = std::fs::remove_dir_all(&runs);
    let latency = latencies
        .lock()
        .expect("lock")
        .iter()
        .filter(|(t, _)| *t >= WINDOW_START_S && *t < end)
        .map(|(_, l)| *l)
        .collect();
    window(&samples, WINDOW_START_S, end, latency)
}

fn ms(v: f64) -> f64 {
    (v * 1e3).round() / 1e3
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let secs: f64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(20.0);
    let quiet = run(0, secs).await;
    let busy = run(100, secs).await;
    let (a, b) = (p99(quiet.tick_ms.clone()), p99(busy.tick_ms.clone()));
    println!(
        "{}",
        serde_json::json!({
            "seconds_each": secs,
            "window_mission_s": [WINDOW_START_S, WINDOW_START_S + secs],
            "ticks_no_clients": quiet.ticks,
            "ticks_100_clients": busy.ticks,
            "tick_p99_ms_no_clients": ms(a),
            "tick_p99_ms_100_clients": ms(b),
            "tick_p50_ms_no_clients": ms(p50(quiet.tick_ms.clone())),
            "tick_p50_ms_100_clients": ms(p50(busy.tick_ms.clone())),
            "ratio": ms(b / a),
            "overruns_no_clients": quiet.overruns,
            "overruns_100_clients": busy.overruns,
            "latency_p99_ms": (p99(busy.latency_ms.clone()) * 1e2).round() / 1e2,
            "latency_samples": busy.latency_ms.len(),
            "peak_rss_mb": (peak_rss_mb() * 10.0).round() / 10.0,
        })
    );
}
