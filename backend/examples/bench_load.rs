//! Load benchmark (issue 13, "the E-STOP always gets through"): the real
//! `comeback sim` server, started under `prlimit --nofile=1024:1024` (so
//! raising its open-file limit to the hard limit still leaves it 1024),
//! serving the default simulated mission in real time (10 Hz control tick),
//! on 127.0.0.1, while this process loads it for `SECONDS` (default 30):
//!
//! - 8 clients (4 previews, 4 plans) posting the most expensive maps the
//!   server accepts in a loop, each on its own kept-alive connection:
//!   10 zones of 2000 vertices (the per-zone and per-map vertex caps), on a
//!   grid of about 4000 × 4000 one-metre cells (under the 4096 × 4096 cap),
//!   with the zones' margin found before the load by bisection as the
//!   largest the rasterising-work cap (64 million cell tests) still accepts;
//!   the plans are drawn on the same map, corner to corner around it;
//! - 2000 idle connections and 100 slow-header ones (a request head sent
//!   one byte every 500 ms, never finished); each one, when the server
//!   closes it, opens again a second later, so the crowd never thins;
//! - 100 WebSocket viewers (`/api/ws`), all reading; the largest gap
//!   between two telemetry messages at any of them is measured;
//! - 20 MJPEG viewers (`/api/camera/stream`) that never read;
//! - 20 E-STOPs (`POST /api/estop`) spaced over the run, each on a fresh
//!   connection (the operator's browser whose kept-alive connection has
//!   timed out since the last click) and timed from connect to response;
//!   each is cleared (`POST /api/estop/clear`, retried until it applies)
//!   before the next, so each is a real latch. At the same moment the same
//!   E-STOP goes over the console's open WebSocket (`{"type":"estop"}`, as
//!   the console sends it beside the POST), timed from send to answer
//!   (`estop_ws_*`). The goal is judged on the POSTs, the harder way in.
//!
//! The viewers and MJPEG streams connect first, the map-work clients half a
//! second before the crowd (as a console open before it would), and the
//! E-STOPs come while the crowd is there. Prints one JSON line: `estop_p50_ms`, `estop_max_ms`
//! (over the accepted ones), `estop_accepted` (of 20), `estop_connect_max_ms`
//! (the TCP connect alone: a SYN dropped by a full accept queue costs the
//! client 1 s before it sends again), `estop_seen_max_ms`
//! (E-STOP sent to the first telemetry showing it latched),
//! `telemetry_gap_max_ms`, `tick_overruns` (the telemetry's count, during
//! the load), `rss_mb_before`/`rss_mb_after` (the server's VmRSS before the
//! load, after the untimed probes of the map, and after it, once the
//! map-work threads have finished what they were doing and 2 s more) and
//! `rss_mb_peak` (VmHWM), the answers the heavy
//! clients got, what became of the crowd's connections, the server's open
//! descriptors at most, `listen_overflows` (the kernel's count of
//! connections dropped at a full listen queue during the load, all sockets
//! of this network namespace) and `meets_goal`.
//!
//! Goals: all 20 E-STOPs accepted, `estop_max_ms` < 100,
//! `telemetry_gap_max_ms` < 500, 0 tick overruns, RSS growth < 64 MB.
//!
//! The RSS figures: glibc once kept the freed 16 MB grids and search
//! buffers in its per-thread arenas, so the growth came out anywhere from
//! 30 to 100 MB from run to run; the server now fixes glibc's mmap
//! threshold at start (`backend/src/steady_malloc.rs`), and a
//! `MALLOC_MMAP_THRESHOLD_` set in this process's environment (which the
//! server inherits) overrides that.
//!
//! Not part of the test suite (timings on a shared machine are not pass or
//! fail). Needs util-linux `prlimit` and the release binary:
//!
//! `cargo build --release -p backend && cargo run --release -p backend --example bench_load [-- SECONDS]`
//!
//! The server is found beside this example's directory
//! (`target/release/comeback`) or at `COMEBACK_BIN`; it is killed (by its
//! pid) and its data folder removed on every way out, Ctrl-C included.

use futures_util::{SinkExt, StreamExt};
use http_body_util::{BodyExt, Full};
use hyper::body::Bytes;
use hyper_util::rt::TokioIo;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::BufRead;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::task::JoinSet;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::Message;

const TOKEN: &str = "bench-load-token-0000";
const HEAVY_CLIENTS: usize = 8;
const IDLE: usize = 2000;
const SLOW: usize = 100;
const VIEWERS: usize = 100;
const MJPEG: usize = 20;
const ESTOPS: usize = 20;
/// A crowd connection closed sooner than this after it was opened was
/// refused at a connection cap or soon pushed out by newer ones; later, it
/// ran out of its header timeout (or was pushed out late).
const SOON: Duration = Duration::from_millis(500);

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(path)
}

/// The server binary: `COMEBACK_BIN`, else `comeback` in the profile
/// directory this example was built into.
fn server_binary() -> Result<PathBuf, String> {
    if let Some(p) = std::env::var_os("COMEBACK_BIN") {
        return Ok(PathBuf::from(p));
    }
    let exe = std::env::current_exe().map_err(|e| format!("current_exe: {e}"))?;
    let bin = exe
        .parent()
        .and_then(Path::parent)
        .map(|d| d.join("comeback"))
        .ok_or("no directory above the example")?;
    if bin.is_file() {
        Ok(bin)
    } else {
        Err(format!(
            "{} not found: `cargo build --release -p backend` first, or set COMEBACK_BIN",
            bin.display()
        ))
    }
}

/// The server process; dropping it kills it by its pid and removes its
/// data folder.
struct Server {
    child: Child,
    data: PathBuf,
}

impl Server {
    fn pid(&self) -> u32 {
        self.child.id()
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.data);
    }
}

/// Starts `prlimit --nofile=1024:1024 -- comeback sim ...` (prlimit execs
/// the server, so the child's pid is the server's) and waits for its
/// `console:` line.
fn start_server() -> Result<(Server, SocketAddr), String> {
    let bin = server_binary()?;
    let data = std::env::temp_dir().join(format!("comeback-bench-load-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&data);
    std::fs::create_dir_all(&data).map_err(|e| format!("{}: {e}", data.display()))?;
    let log = std::fs::File::create(data.join("server.stderr"))
        .map_err(|e| format!("server log: {e}"))?;
    let child = Command::new("prlimit")
        .arg("--nofile=1024:1024")
        .arg("--")
        .arg(&bin)
        .args([
            "sim",
            "--bind",
            "127.0.0.1:0",
            "--token",
            TOKEN,
            "--speed",
            "1",
        ])
        .arg("--data-dir")
        .arg(&data)
        .current_dir(repo(""))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::from(log))
        .spawn()
        .map_err(|e| {
            format!(
                "prlimit {}: {e} (is util-linux prlimit installed?)",
                bin.display()
            )
        })?;
    let mut server = Server { child, data };
    let stdout = server.child.stdout.take().ok_or("no stdout")?;
    let (tx, rx) = std::sync::mpsc::channel();
    // Reads the console line, then drains stdout until the server exits
    // (the summary it prints must not meet a closed pipe).
    std::thread::spawn(move || {
        let mut lines = std::io::BufReader::new(stdout).lines();
        for line in lines.by_ref().map_while(Result::ok) {
            if line.starts_with("console: ") {
                let _ = tx.send(line);
                break;
            }
        }
        for _ in lines {}
    });
    let line = rx
        .recv_timeout(Duration::from_secs(30))
        .map_err(|_| "the server printed no console line within 30 s".to_string())?;
    let addr = line
        .trim()
        .strip_prefix("console: http://")
        .and_then(|r| r.split('/').next())
        .and_then(|a| a.parse().ok())
        .ok_or_else(|| format!("console line: {line:?}"))?;
    let comm = std::fs::read_to_string(format!("/proc/{}/comm", server.pid())).unwrap_or_default();
    if comm.trim() != "comeback" {
        let _ = server.child.kill();
        return Err(format!("pid {} is {comm:?}, not the server", server.pid()));
    }
    Ok((server, addr))
}

/// A field of /proc/PID/status in MB (`VmRSS`, `VmHWM`).
fn proc_mb(pid: u32, field: &str) -> f64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(field))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| (kb / 1024.0 * 10.0).round() / 10.0)
}

/// Whether every `map-work-N` thread of the server is asleep (waiting for
/// a job), from /proc/PID/task/*/stat.
fn map_work_idle(pid: u32) -> bool {
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return false;
    };
    tasks.filter_map(Result::ok).all(|t| {
        let stat = std::fs::read_to_string(t.path().join("stat")).unwrap_or_default();
        // "TID (comm) STATE ...": comm may hold spaces, so split at the last ')'.
        match stat.rsplit_once(')') {
            Some((head, tail)) if head.contains("(map-work-") => tail.trim_start().starts_with('S'),
            _ => true,
        }
    })
}

/// The kernel's count of connections dropped because a listen queue was
/// full (`TcpExt: ListenOverflows`, this network namespace, every socket).
fn listen_overflows() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/net/netstat").ok()?;
    let mut lines = text.lines().filter(|l| l.starts_with("TcpExt:"));
    let (names, values) = (lines.next()?, lines.next()?);
    let i = names
        .split_whitespace()
        .position(|n| n == "ListenOverflows")?;
    values.split_whitespace().nth(i)?.parse().ok()
}

fn open_fds(pid: u32) -> usize {
    std::fs::read_dir(format!("/proc/{pid}/fd")).map_or(0, Iterator::count)
}

/// One HTTP/1.1 connection to the server (hyper's client).
struct Conn {
    sender: hyper::client::conn::http1::SendRequest<Full<Bytes>>,
}

impl Conn {
    async fn open(addr: SocketAddr) -> Result<Self, String> {
        let tcp = TcpStream::connect(addr)
            .await
            .map_err(|e| format!("connect: {e}"))?;
        let _ = tcp.set_nodelay(true);
        let (sender, conn) = hyper::client::conn::http1::handshake(TokioIo::new(tcp))
            .await
            .map_err(|e| format!("handshake: {e}"))?;
        tokio::spawn(async move {
            let _ = conn.await;
        });
        Ok(Self { sender })
    }

    /// Status and body; `Err` when the connection was closed or failed.
    async fn send(
        &mut self,
        addr: SocketAddr,
        method: &str,
        path: &str,
        body: Bytes,
    ) -> Result<(u16, Bytes), String> {
        self.sender
            .ready()
            .await
            .map_err(|e| format!("not ready: {e}"))?;
        let req = hyper::Request::builder()
            .method(method)
            .uri(path)
            .header("host", addr.to_string())
            .header("authorization", format!("Bearer {TOKEN}"))
            .header("content-type", "application/json")
            .body(Full::new(body))
            .map_err(|e| e.to_string())?;
        let resp = self
            .sender
            .send_request(req)
            .await
            .map_err(|e| format!("request: {e}"))?;
        let status = resp.status().as_u16();
        let body = resp
            .into_body()
            .collect()
            .await
            .map_err(|e| format!("body: {e}"))?
            .to_bytes();
        Ok((status, body))
    }
}

/// One request on a connection of its own.
async fn once(
    addr: SocketAddr,
    method: &str,
    path: &str,
    body: Bytes,
) -> Result<(u16, Bytes), String> {
    Conn::open(addr).await?.send(addr, method, path, body).await
}

// ---------------------------------------------------------------- the map

/// The map's centre (White Lake, as the shipped maps) and its side.
const LAT0: f64 = 39.79;
const LON0: f64 = -119.97;
/// Nominal side in metres: about 4030 one-metre cells once the box is
/// turned into UTM (the cap is 4096 a side).
const SIDE_M: f64 = 3900.0;
const M_PER_DEG_LAT: f64 = 111_000.0;

fn m_per_deg_lon() -> f64 {
    111_320.0 * LAT0.to_radians().cos()
}

/// [lon, lat] of a point `x` m east and `y` m north of the centre.
fn lon_lat(x: f64, y: f64) -> [f64; 2] {
    let r = |v: f64| (v * 1e7).round() / 1e7;
    [r(LON0 + x / m_per_deg_lon()), r(LAT0 + y / M_PER_DEG_LAT)]
}

/// 10 disks of 2000 vertices (20 000 in all: both vertex caps exactly),
/// two of them overlapping across the map's diagonal so that a plan from
/// corner to corner must go round.
fn map_value(margin_m: f64) -> Value {
    const VERTICES: usize = 2000;
    const RADIUS_M: f64 = 350.0;
    let centres = [
        (-200.0, 200.0),
        (200.0, -200.0),
        (-1300.0, 0.0),
        (1300.0, 0.0),
        (0.0, -1300.0),
        (0.0, 1300.0),
        (-1300.0, 1300.0),
        (1300.0, -1300.0),
        (-800.0, -350.0),
        (800.0, 350.0),
    ];
    let features: Vec<Value> = centres
        .iter()
        .enumerate()
        .map(|(i, (cx, cy))| {
            let ring: Vec<[f64; 2]> = (0..VERTICES)
                .map(|k| {
                    let a = k as f64 / VERTICES as f64 * std::f64::consts::TAU;
                    lon_lat(cx + RADIUS_M * a.cos(), cy + RADIUS_M * a.sin())
                })
                .collect();
            json!({"type": "Feature",
                "properties": {"name": format!("disk {i}"), "kind": "polygon", "margin_m": margin_m},
                "geometry": {"type": "Polygon", "coordinates": [ring]}})
        })
        .collect();
    let h = SIDE_M / 2.0;
    let [west, south] = lon_lat(-h, -h);
    let [east, north] = lon_lat(h, h);
    json!({
        "zones": {"type": "FeatureCollection", "features": features},
        "bounds": {"south": south, "west": west, "north": north, "east": east},
        "cell_m": 1.0,
    })
}

fn plan_body(map: &Value) -> Bytes {
    let c = SIDE_M / 2.0 - 50.0;
    let [from_lon, from_lat] = lon_lat(-c, -c);
    let [to_lon, to_lat] = lon_lat(c, c);
    Bytes::from(
        json!({"draft": map, "from": [from_lat, from_lon], "to": [to_lat, to_lon]}).to_string(),
    )
}

/// What a preview of `margin_m` got: status, answer, time. Asked again
/// when it ran out of its time budget (the map-work threads run at the
/// lowest priority: on a busy machine they may wait).
async fn probe(addr: SocketAddr, margin_m: f64) -> Result<(u16, Value, f64), String> {
    let body = Bytes::from(map_value(margin_m).to_string());
    let mut tries = 0;
    loop {
        let t0 = Instant::now();
        let (status, bytes) = once(addr, "POST", "/api/maps/preview", body.clone()).await?;
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let v: Value = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
        tries += 1;
        if v["error"]["code"] != "time_budget" || tries == 5 {
            return Ok((status, v, ms));
        }
    }
}

/// The largest whole-metre margin the rasterising-work cap accepts: the
/// most expensive preview the server will do.
async fn worst_margin(addr: SocketAddr) -> Result<(f64, Value), String> {
    let (status, v, ms) = probe(addr, 0.0).await?;
    if status != 200 {
        return Err(format!("the preview with no margin got {status}: {v}"));
    }
    let mut best = (0.0, ms, v);
    let (mut lo, mut hi) = (0.0_f64, 128.0_f64);
    while hi - lo > 1.0 {
        let mid = ((lo + hi) / 2.0).round();
        let (status, v, ms) = probe(addr, mid).await?;
        match status {
            200 => {
                lo = mid;
                best = (mid, ms, v);
            }
            422 if v["error"]["message"]
                .as_str()
                .is_some_and(|m| m.contains("cell tests")) =>
            {
                hi = mid;
            }
            _ => return Err(format!("a preview with margin {mid} m got {status}: {v}")),
        }
    }
    let (margin, ms, v) = best;
    Ok((
        margin,
        json!({
            "margin_m": margin,
            "cells": v["total_cells"],
            "width": v["width"],
            "height": v["height"],
            "blocked_cells": v["blocked_cells"],
            "ms_alone": ms.round(),
        }),
    ))
}

// ---------------------------------------------------------------- the load

#[derive(Default)]
struct Counts(Mutex<BTreeMap<String, u64>>);

impl Counts {
    fn add(&self, key: impl Into<String>) {
        *self
            .0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .entry(key.into())
            .or_insert(0) += 1;
    }

    fn json(&self) -> Value {
        json!(*self.0.lock().unwrap_or_else(|e| e.into_inner()))
    }
}

/// One heavy client: the same request in a loop on a kept-alive
/// connection, opened again when the server closes it.
async fn heavy(addr: SocketAddr, path: &'static str, body: Bytes, counts: Arc<Counts>) {
    let mut conn: Option<Conn> = None;
    loop {
        if conn.is_none() {
            match Conn::open(addr).await {
                Ok(c) => conn = Some(c),
                Err(_) => {
                    counts.add("connect_failed");
                    tokio::time::sleep(Duration::from_millis(200)).await;
                    continue;
                }
            }
        }
        let Some(c) = conn.as_mut() else { continue };
        match c.send(addr, "POST", path, body.clone()).await {
            Ok((status, bytes)) => {
                let code = serde_json::from_slice::<Value>(&bytes)
                    .ok()
                    .and_then(|v| v["error"]["code"].as_str().map(String::from));
                counts.add(match code {
                    Some(code) => format!("{status} {code}"),
                    None => status.to_string(),
                });
                if status == 503 {
                    // Busy: as the Map Tool would, try again shortly.
                    tokio::time::sleep(Duration::from_millis(100)).await;
                }
            }
            Err(_) => {
                counts.add("closed");
                conn = None;
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
        }
    }
}

/// What became of the crowd's connections.
#[derive(Default)]
struct Crowd {
    opened: AtomicU64,
    connect_failed: AtomicU64,
    closed_soon: AtomicU64,
    closed_later: AtomicU64,
}

/// Records how a crowd connection ended, then waits before the next.
async fn crowd_closed(crowd: &Crowd, opened_at: Instant) {
    if opened_at.elapsed() < SOON {
        crowd.closed_soon.fetch_add(1, Ordering::Relaxed);
    } else {
        crowd.closed_later.fetch_add(1, Ordering::Relaxed);
    }
    tokio::time::sleep(Duration::from_secs(1)).await;
}

/// A connection that sends nothing, opened again a second after the
/// server closes it.
async fn idle(addr: SocketAddr, crowd: Arc<Crowd>) {
    loop {
        let Ok(mut s) = TcpStream::connect(addr).await else {
            crowd.connect_failed.fetch_add(1, Ordering::Relaxed);
            tokio::time::sleep(Duration::from_secs(1)).await;
            continue;
        };
        let at = Instant::now();
        crowd.opened.fetch_add(1, Ordering::Relaxed);
        let mut b = [0u8; 64];
        while matches!(s.read(&mut b).await, Ok(n) if n > 0) {}
        drop(s);
        crowd_closed(&crowd, at).await;
    }
}

/// A connection that sends a request head one byte every 500 ms and never
/// ends it.
async fn slow(addr: SocketAddr, crowd: Arc<Crowd>) {
    loop {
        let Ok(s) = TcpStream::connect(addr).await else {
            crowd.connect_failed.fetch_add(1, Ordering::Relaxed);
            tokio::time::sleep(Duration::from_secs(1)).await;
            continue;
        };
        let at = Instant::now();
        crowd.opened.fetch_add(1, Ordering::Relaxed);
        let (mut r, mut w) = s.into_split();
        let head = format!("GET /api/telemetry HTTP/1.1\r\nHost: {addr}\r\nX-Slow: ");
        let writer = async {
            for b in head.bytes().chain(std::iter::repeat(b'a')) {
                if w.write_all(&[b]).await.is_err() {
                    return;
                }
                tokio::time::sleep(Duration::from_millis(500)).await;
            }
        };
        let mut buf = [0u8; 64];
        let reader = async { while matches!(r.read(&mut buf).await, Ok(n) if n > 0) {} };
        tokio::select! {
            () = writer => {}
            () = reader => {}
        }
        drop((r, w));
        crowd_closed(&crowd, at).await;
    }
}

/// What one reading viewer saw.
#[derive(Default)]
struct Viewer {
    last: Option<Instant>,
    max_gap: Duration,
    messages: u64,
    ended: bool,
}

/// What viewer 0 reads from each snapshot.
#[derive(Debug, Clone, Copy, Default)]
struct Snapshot {
    estop: bool,
    overruns: u64,
    t: f64,
}

async fn connect_viewer(
    addr: SocketAddr,
) -> Result<tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<TcpStream>>, String>
{
    let mut req = format!("ws://{addr}/api/ws")
        .into_client_request()
        .map_err(|e| e.to_string())?;
    req.headers_mut().insert(
        "authorization",
        format!("Bearer {TOKEN}")
            .parse()
            .map_err(|_| "header".to_string())?,
    );
    let (ws, _) = tokio_tungstenite::connect_async(req)
        .await
        .map_err(|e| format!("WebSocket: {e}"))?;
    Ok(ws)
}

/// Reads telemetry until the connection ends; gaps count while `measuring`.
async fn view(
    ws: tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<TcpStream>>,
    stat: Arc<Mutex<Viewer>>,
    measuring: Arc<AtomicBool>,
    snapshots: Option<tokio::sync::watch::Sender<Snapshot>>,
) {
    let (_tx, mut rx) = ws.split();
    while let Some(Ok(msg)) = rx.next().await {
        let Message::Text(text) = msg else { continue };
        if !text.starts_with("{\"type\":\"telemetry\"") {
            continue;
        }
        let now = Instant::now();
        {
            let mut s = stat.lock().unwrap_or_else(|e| e.into_inner());
            s.messages += 1;
            if measuring.load(Ordering::Relaxed) {
                if let Some(last) = s.last {
                    s.max_gap = s.max_gap.max(now - last);
                }
                s.last = Some(now);
            } else {
                s.last = None;
            }
        }
        if let Some(tx) = &snapshots {
            if let Ok(v) = serde_json::from_str::<Value>(&text) {
                let d = &v["data"];
                tx.send_replace(Snapshot {
                    estop: d["estop"].as_bool().unwrap_or(false),
                    overruns: d["tick_overruns"].as_u64().unwrap_or(0),
                    t: d["t"].as_f64().unwrap_or(f64::NAN),
                });
            }
        }
    }
    stat.lock().unwrap_or_else(|e| e.into_inner()).ended = true;
}

/// An MJPEG stream asked for and never read.
async fn mjpeg_unread(addr: SocketAddr) -> Result<TcpStream, String> {
    let mut s = TcpStream::connect(addr)
        .await
        .map_err(|e| format!("MJPEG connect: {e}"))?;
    let req = format!(
        "GET /api/camera/stream HTTP/1.1\r\nHost: {addr}\r\nAuthorization: Bearer {TOKEN}\r\n\r\n"
    );
    s.write_all(req.as_bytes())
        .await
        .map_err(|e| format!("MJPEG request: {e}"))?;
    Ok(s)
}

/// The E-STOPs and what they got.
#[derive(Debug, Default)]
struct Estops {
    accepted_ms: Vec<f64>,
    /// The TCP connect alone (a SYN the kernel dropped costs 1 s).
    connect_ms: Vec<f64>,
    /// E-STOP sent to the first telemetry showing it latched.
    seen_ms: Vec<f64>,
    /// Why the others failed, counted.
    not_accepted: BTreeMap<String, u64>,
    clear_attempts: u64,
    clears_failed: u64,
    /// The same E-STOP sent at the same moment over the console's open
    /// WebSocket: send to the server's `estop` answer.
    ws_accepted_ms: Vec<f64>,
    ws_not_accepted: BTreeMap<String, u64>,
}

type Socket = tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<TcpStream>>;

/// The console's socket: a sender for `{"type":"estop"}` and the server's
/// answers to it (its other messages are read and dropped meanwhile, so
/// none pile up in front of an answer).
fn console_link(
    ws: Socket,
) -> (
    futures_util::stream::SplitSink<Socket, Message>,
    tokio::sync::mpsc::UnboundedReceiver<Value>,
) {
    let (tx, mut rx) = ws.split();
    let (answers_tx, answers) = tokio::sync::mpsc::unbounded_channel();
    tokio::spawn(async move {
        while let Some(Ok(msg)) = rx.next().await {
            let Message::Text(text) = msg else { continue };
            if let Ok(v) = serde_json::from_str::<Value>(&text) {
                if v["type"] == "estop" && answers_tx.send(v["data"].clone()).is_err() {
                    return;
                }
            }
        }
    });
    (tx, answers)
}

/// One E-STOP over the console's socket; the time to its answer.
async fn estop_over_socket(
    tx: &mut futures_util::stream::SplitSink<Socket, Message>,
    answers: &mut tokio::sync::mpsc::UnboundedReceiver<Value>,
) -> Result<f64, String> {
    let t0 = Instant::now();
    tx.send(Message::Text(r#"{"type":"estop"}"#.into()))
        .await
        .map_err(|e| format!("socket send: {e}"))?;
    match tokio::time::timeout(Duration::from_secs(5), answers.recv()).await {
        Ok(Some(a)) if a["queued"] == "estop" => Ok(t0.elapsed().as_secs_f64() * 1e3),
        Ok(Some(a)) => Err(format!("answer {a}")),
        Ok(None) => Err("socket closed".into()),
        Err(_) => Err("no answer within 5 s".into()),
    }
}

/// 20 E-STOPs, one every `spacing`, each cleared half way to the next.
async fn estops(
    addr: SocketAddr,
    spacing: Duration,
    snaps: tokio::sync::watch::Receiver<Snapshot>,
    console: Socket,
) -> Estops {
    let mut out = Estops::default();
    let (mut link, mut answers) = console_link(console);
    let start = tokio::time::Instant::now() + Duration::from_secs(1);
    for i in 0..ESTOPS {
        let at = start + spacing * i as u32;
        tokio::time::sleep_until(at).await;
        let mut snaps = snaps.clone();
        snaps.borrow_and_update();
        let t0 = Instant::now();
        let mut connect_ms = None;
        let post = async {
            match Conn::open(addr).await {
                Ok(mut c) => {
                    connect_ms = Some(t0.elapsed().as_secs_f64() * 1e3);
                    c.send(addr, "POST", "/api/estop", Bytes::new()).await
                }
                Err(e) => Err(e),
            }
        };
        let (sent, over_socket) = tokio::join!(post, estop_over_socket(&mut link, &mut answers));
        out.connect_ms.extend(connect_ms);
        match over_socket {
            Ok(ms) => out.ws_accepted_ms.push(ms),
            Err(e) => *out.ws_not_accepted.entry(e).or_insert(0) += 1,
        }
        match sent {
            Ok((202, _)) => {
                out.accepted_ms.push(t0.elapsed().as_secs_f64() * 1e3);
                if tokio::time::timeout(Duration::from_secs(1), snaps.wait_for(|s| s.estop))
                    .await
                    .is_ok_and(|r| r.is_ok())
                {
                    out.seen_ms.push(t0.elapsed().as_secs_f64() * 1e3);
                }
            }
            Ok((status, _)) => *out.not_accepted.entry(status.to_string()).or_insert(0) += 1,
            Err(e) => *out.not_accepted.entry(e).or_insert(0) += 1,
        }
        // Clear it before the next, retrying while the crowd refuses us.
        let clear_by = at + spacing.mul_f64(0.9);
        tokio::time::sleep_until(at + spacing / 2).await;
        loop {
            out.clear_attempts += 1;
            match once(addr, "POST", "/api/estop/clear", Bytes::new()).await {
                Ok((202 | 409, _)) => break,
                _ if tokio::time::Instant::now() >= clear_by => {
                    out.clears_failed += 1;
                    break;
                }
                _ => tokio::time::sleep(Duration::from_millis(50)).await,
            }
        }
        let _ =
            tokio::time::timeout(Duration::from_millis(500), snaps.wait_for(|s| !s.estop)).await;
    }
    out
}

fn p50(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn ms1(v: f64) -> Value {
    if v.is_finite() {
        json!((v * 10.0).round() / 10.0)
    } else {
        Value::Null
    }
}

async fn run(server: &Server, addr: SocketAddr, secs: f64) -> Result<Value, String> {
    let pid = server.pid();
    // The server is up once health answers; then let the mission settle.
    let mut up = false;
    for _ in 0..100 {
        if matches!(
            once(addr, "GET", "/api/health", Bytes::new()).await,
            Ok((200, _))
        ) {
            up = true;
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    if !up {
        return Err("the server never answered /api/health".into());
    }
    let rss_start = proc_mb(pid, "VmRSS:");
    let (margin, preview) = worst_margin(addr).await?;
    let map = map_value(margin);
    let preview_body = Bytes::from(map.to_string());
    let plan = plan_body(&map);
    let t0 = Instant::now();
    let (plan_status, plan_answer) = once(addr, "POST", "/api/plan", plan.clone()).await?;
    let plan_alone = json!({
        "status": plan_status,
        "ms_alone": t0.elapsed().as_millis(),
        "expanded": serde_json::from_slice::<Value>(&plan_answer).ok().map(|v| {
            if plan_status == 200 { v["expanded"].clone() } else { v["error"].clone() }
        }),
        "body_kb": plan.len() / 1024,
    });
    tokio::time::sleep(Duration::from_secs(2)).await;

    // Viewers and streams first, as a console open before the crowd.
    let measuring = Arc::new(AtomicBool::new(false));
    let (snap_tx, snaps) = tokio::sync::watch::channel(Snapshot::default());
    let mut snap_tx = Some(snap_tx);
    let mut viewers = JoinSet::new();
    let mut stats = Vec::new();
    for _ in 0..VIEWERS {
        let ws = connect_viewer(addr).await?;
        let stat = Arc::new(Mutex::new(Viewer::default()));
        stats.push(stat.clone());
        viewers.spawn(view(ws, stat, measuring.clone(), snap_tx.take()));
    }
    // The operator's console: its socket carries the E-STOP too.
    let console = connect_viewer(addr).await?;
    let mut streams = Vec::new();
    for _ in 0..MJPEG {
        streams.push(mjpeg_unread(addr).await?);
    }
    tokio::time::sleep(Duration::from_secs(1)).await;
    let rss_before = proc_mb(pid, "VmRSS:");
    let before = *snaps.borrow();

    // The load: the map work first (its clients keep their connections
    // busy, as the Map Tool's would), then the crowd.
    measuring.store(true, Ordering::Relaxed);
    let load_start = Instant::now();
    let overflows_before = listen_overflows();
    let mut load = JoinSet::new();
    let (previews, plans) = (Arc::new(Counts::default()), Arc::new(Counts::default()));
    for i in 0..HEAVY_CLIENTS {
        if i % 2 == 0 {
            load.spawn(heavy(
                addr,
                "/api/maps/preview",
                preview_body.clone(),
                previews.clone(),
            ));
        } else {
            load.spawn(heavy(addr, "/api/plan", plan.clone(), plans.clone()));
        }
    }
    tokio::time::sleep(Duration::from_millis(500)).await;
    let crowd = Arc::new(Crowd::default());
    for _ in 0..IDLE {
        load.spawn(idle(addr, crowd.clone()));
    }
    for _ in 0..SLOW {
        load.spawn(slow(addr, crowd.clone()));
    }
    let spacing = Duration::from_secs_f64((secs - 2.0).max(2.0) / ESTOPS as f64);
    let estop_task = tokio::spawn(estops(addr, spacing, snaps.clone(), console));
    let mut fds_max = 0;
    let end = load_start + Duration::from_secs_f64(secs);
    while Instant::now() < end || !estop_task.is_finished() {
        fds_max = fds_max.max(open_fds(pid));
        tokio::time::sleep(Duration::from_millis(250)).await;
        if Instant::now() > end + Duration::from_secs(30) {
            break;
        }
    }
    let load_s = load_start.elapsed().as_secs_f64();
    measuring.store(false, Ordering::Relaxed);
    let load_end = Instant::now();
    let overflows = listen_overflows()
        .zip(overflows_before)
        .map(|(a, b)| a.saturating_sub(b));
    let after = *snaps.borrow();
    let estops = if estop_task.is_finished() {
        estop_task.await.map_err(|e| format!("E-STOP task: {e}"))?
    } else {
        estop_task.abort();
        return Err("the E-STOPs did not finish within 30 s of the load's end".into());
    };
    load.shutdown().await;
    // The gap at each viewer, up to the load's end for one that went quiet.
    let (mut gap, mut ended, mut messages) = (Duration::ZERO, 0, 0);
    for s in &stats {
        let s = s.lock().unwrap_or_else(|e| e.into_inner());
        gap = gap.max(s.max_gap);
        if let Some(last) = s.last {
            gap = gap.max(load_end.saturating_duration_since(last));
        }
        ended += usize::from(s.ended);
        messages += s.messages;
    }
    viewers.shutdown().await;
    drop(streams);
    // Map work already running goes on after its client has gone: wait for
    // the map-work threads to be idle, then 2 s more.
    let settle = Instant::now();
    let mut quiet = 0;
    while quiet < 5 && settle.elapsed() < Duration::from_secs(30) {
        quiet = if map_work_idle(pid) { quiet + 1 } else { 0 };
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let settle_ms = settle.elapsed().as_millis();
    tokio::time::sleep(Duration::from_secs(2)).await;
    let rss_after = proc_mb(pid, "VmRSS:");
    let rss_peak = proc_mb(pid, "VmHWM:");

    let accepted = estops.accepted_ms.len();
    let estop_max = estops.accepted_ms.iter().copied().fold(f64::NAN, f64::max);
    let seen_max = estops.seen_ms.iter().copied().fold(f64::NAN, f64::max);
    let gap_ms = gap.as_secs_f64() * 1e3;
    let overruns = after.overruns.saturating_sub(before.overruns);
    let growth = rss_after - rss_before;
    let meets_goal = accepted == ESTOPS
        && estop_max < 100.0
        && gap_ms < 500.0
        && overruns == 0
        && ended == 0
        && growth < 64.0;
    Ok(json!({
        "seconds": (load_s * 10.0).round() / 10.0,
        "estop_p50_ms": ms1(p50(estops.accepted_ms.clone())),
        "estop_max_ms": ms1(estop_max),
        "estop_accepted": accepted,
        "estop_not_accepted": estops.not_accepted,
        "estop_connect_max_ms": ms1(estops.connect_ms.iter().copied().fold(f64::NAN, f64::max)),
        "estop_seen_max_ms": ms1(seen_max),
        "estop_seen": estops.seen_ms.len(),
        "estop_ws_p50_ms": ms1(p50(estops.ws_accepted_ms.clone())),
        "estop_ws_max_ms": ms1(estops.ws_accepted_ms.iter().copied().fold(f64::NAN, f64::max)),
        "estop_ws_accepted": estops.ws_accepted_ms.len(),
        "estop_ws_not_accepted": estops.ws_not_accepted,
        "estop_clear_attempts": estops.clear_attempts,
        "estop_clears_failed": estops.clears_failed,
        "telemetry_gap_max_ms": ms1(gap_ms),
        "telemetry_messages": messages,
        "viewers_disconnected": ended,
        "tick_overruns": overruns,
        "tick_overruns_total": after.overruns,
        "mission_s_during_load": ms1(after.t - before.t),
        "rss_mb_at_start": rss_start,
        "rss_mb_before": rss_before,
        "rss_mb_after": rss_after,
        "rss_mb_peak": rss_peak,
        "settle_ms": settle_ms,
        "server_fds_max": fds_max,
        "listen_overflows": overflows,
        "crowd": {
            "opened": crowd.opened.load(Ordering::Relaxed),
            "closed_within_500ms": crowd.closed_soon.load(Ordering::Relaxed),
            "closed_later": crowd.closed_later.load(Ordering::Relaxed),
            "connect_failed": crowd.connect_failed.load(Ordering::Relaxed),
        },
        "previews": previews.json(),
        "plans": plans.json(),
        "preview_map": preview,
        "plan_map": plan_alone,
        "meets_goal": meets_goal,
    }))
}

fn main() -> ExitCode {
    let secs: f64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(30.0);
    // ~2150 sockets of our own: the same raise the server makes at start.
    if let Err(e) = backend::listen::raise_nofile_limit() {
        eprintln!("bench_load: could not raise the open-file limit: {e}");
    }
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(r) => r,
        Err(e) => {
            eprintln!("bench_load: runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    let (server, addr) = match start_server() {
        Ok(v) => v,
        Err(e) => {
            eprintln!("bench_load: {e}");
            return ExitCode::FAILURE;
        }
    };
    // The server is dropped (killed by pid) on every way out of here.
    let result = runtime.block_on(async {
        tokio::select! {
            r = tokio::time::timeout(Duration::from_secs_f64(secs + 180.0), run(&server, addr, secs)) => {
                r.unwrap_or_else(|_| Err("the benchmark took too long".into()))
            }
            _ = tokio::signal::ctrl_c() => Err("interrupted".into()),
        }
    });
    runtime.shutdown_timeout(Duration::from_secs(2));
    let log = server.data.join("server.stderr");
    let tail = std::fs::read_to_string(&log).unwrap_or_default();
    drop(server);
    match result {
        Ok(v) => {
            println!("{v}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("bench_load: {e}");
            let lines: Vec<&str> = tail.lines().collect();
            for l in &lines[lines.len().saturating_sub(20)..] {
                eprintln!("  server: {l}");
            }
            ExitCode::FAILURE
        }
    }
}
