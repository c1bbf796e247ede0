//! Fan-out benchmark: a 10 Hz real-time simulated mission served to 0 and
//! then 100 WebSocket viewers, one of which never reads. Prints one JSON
//! line: `tick_p99_ms_no_clients`, `tick_p99_ms_100_clients`, `ratio`
//! (goal <= 1.1: viewers must not slow the control tick), `latency_p99_ms`
//! (publish to delivery at the reading viewers; goal < 20), `overruns`
//! (ticks longer than their period) and `peak_rss_mb` (goal < 64).
//!
//! `cargo run --release -p backend --example bench_fanout [-- SECONDS]`

use backend::live;
use backend::{app, AppState};
use futures_util::StreamExt;
use rover::controller::config::RoverConfig;
use rover::mission::{MissionCommand, SimOptions};
use rover::sim::Scenario;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};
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

/// Collects `last_tick_ms` from every published snapshot for `secs`.
async fn tick_times(live: &live::Live, secs: f64) -> Vec<f64> {
    let mut rx = live.telemetry.clone();
    let mut out = Vec::new();
    let deadline = tokio::time::Instant::now() + Duration::from_secs_f64(secs);
    while let Ok(Ok(())) = tokio::time::timeout_at(deadline, rx.changed()).await {
        out.push(rx.borrow_and_update().last_tick_ms);
    }
    out
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let secs: f64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(20.0);
    let scenario = Scenario::load(&repo("scenarios/white_lake.toml")).expect("scenario");
    let config = RoverConfig::load(&repo("configs/gps_cmps_beacon.toml")).expect("config");
    let runs = std::env::temp_dir().join(format!("comeback-bench-fanout-{}", std::process::id()));
    let opts = SimOptions {
        runs_dir: runs.clone(),
        pace: Some(1.0),
        ..SimOptions::default()
    };
    let (live, handle) = live::spawn_sim(scenario, config, opts).expect("mission thread");

    let quiet = tick_times(&live, secs).await;

    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let state = AppState::new(TOKEN, live.clone(), runs.clone(), repo("maps"), None);
    tokio::spawn(async move {
        let _ = axum::serve(listener, app(state)).await;
    });
    let latencies = Arc::new(Mutex::new(Vec::new()));
    let mut sockets = Vec::new();
    for i in 0..100 {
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
                        if let Some(sent) = v["data"]["published_unix_ms"].as_f64() {
                            latencies.lock().expect("lock").push(received - sent);
                        }
                    }
                }
            }
        });
    }
    // Let the connection storm settle before measuring.
    tokio::time::sleep(Duration::from_secs(2)).await;
    latencies.lock().expect("lock").clear();
    let busy = tick_times(&live, secs).await;
    let overruns = live.telemetry.borrow().tick_overruns;
    live.command(MissionCommand::Abort);
    let _ = tokio::task::spawn_blocking(move || handle.join()).await;
    let latency = latencies.lock().expect("lock").clone();
    let (a, b) = (p99(quiet.clone()), p99(busy.clone()));
    println!(
        "{}",
        serde_json::json!({
            "seconds_each": secs,
            "ticks_no_clients": quiet.len(),
            "ticks_100_clients": busy.len(),
            "tick_p99_ms_no_clients": (a * 1e3).round() / 1e3,
            "tick_p99_ms_100_clients": (b * 1e3).round() / 1e3,
            "tick_p50_ms_no_clients": (p50(quiet.clone()) * 1e3).round() / 1e3,
            "tick_p50_ms_100_clients": (p50(busy.clone()) * 1e3).round() / 1e3,
            "ratio": ((b / a) * 1e3).round() / 1e3,
            "latency_p99_ms": (p99(latency.clone()) * 1e2).round() / 1e2,
            "latency_samples": latency.len(),
            "overruns": overruns,
            "peak_rss_mb": (peak_rss_mb() * 10.0).round() / 10.0,
        })
    );
    drop(sockets);
    let _ = std::fs::remove_dir_all(&runs);
}
