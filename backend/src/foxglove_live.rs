//! The running mission live in Foxglove (`--foxglove-bind`): the run
//! record's channels that the live data carries, on the Foxglove WebSocket
//! protocol (the `foxglove` crate's server, subprotocol `foxglove.sdk.v1`).
//!
//! The data are the console's: the telemetry `watch` and the run-log
//! `broadcast` of [`Live`]. One task of its own reads them and logs to the
//! channels; the crate queues each client's messages and drops the oldest
//! when a client falls behind, so nothing here waits for a client, and the
//! control loop never sees this at all. A channel no client subscribes to
//! costs nothing (not even its JSON), and the run log is only subscribed to
//! while a client subscribes to `/log` (the loop copies a record only when
//! someone listens).
//!
//! The protocol's handshake carries no token, and the crate's server has
//! no hook to refuse a client (its listener hears of a connection after
//! the fact, without its address): hence loopback only unless the operator
//! says otherwise (`check_bind`).

use crate::live::Live;
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{Context, PartialMetadata, RawChannel, Schema, WebSocketServerHandle};
use rover::controller::telemetry::Telemetry;
use rover::record::{schemas, sink, topics};
use serde_json::Value;
use std::net::{SocketAddr, ToSocketAddrs};
use std::sync::Arc;
use tokio::sync::{broadcast, watch};

/// The address `--foxglove-bind` names, refused unless it is loopback or
/// `allow_remote` (`--foxglove-allow-remote`) says otherwise.
pub fn check_bind(bind: &str, allow_remote: bool) -> Result<SocketAddr, String> {
    let addrs: Vec<SocketAddr> = match bind.parse::<SocketAddr>() {
        Ok(a) => vec![a],
        Err(_) => bind
            .to_socket_addrs()
            .map_err(|e| format!("--foxglove-bind {bind}: {e} (give HOST:PORT)"))?
            .collect(),
    };
    let Some(first) = addrs.first().copied() else {
        return Err(format!("--foxglove-bind {bind}: names no address"));
    };
    let loopback = addrs.iter().all(|a| a.ip().to_canonical().is_loopback());
    if !loopback && !allow_remote {
        return Err(format!(
            "--foxglove-bind {bind}: not a loopback address. The Foxglove WebSocket protocol \
             has no access token: anyone who can reach the port sees the telemetry and the \
             run log (read-only). Add --foxglove-allow-remote to serve it there anyway, or \
             bind 127.0.0.1 and reach it through an SSH tunnel"
        ));
    }
    Ok(first)
}

/// How many clients subscribe to `/log` (the crate tells the listener).
struct LogSubscribers(watch::Sender<usize>);

impl ServerListener for LogSubscribers {
    fn on_subscribe(&self, _client: Client, channel: ChannelView) {
        if channel.topic() == topics::LOG {
            self.0.send_modify(|n| *n += 1);
        }
    }

    fn on_unsubscribe(&self, _client: Client, channel: ChannelView) {
        if channel.topic() == topics::LOG {
            self.0.send_modify(|n| *n = n.saturating_sub(1));
        }
    }
}

/// The channels served, each as the run record declares it.
struct Channels {
    telemetry: Arc<RawChannel>,
    log: Arc<RawChannel>,
    estimate: Arc<RawChannel>,
    beacon: Arc<RawChannel>,
    truth: Arc<RawChannel>,
    summary: Arc<RawChannel>,
}

fn channel(
    ctx: &Arc<Context>,
    topic: &str,
    name: &str,
    schema: Value,
) -> Result<Arc<RawChannel>, String> {
    let data = serde_json::to_vec(&schema).map_err(|e| e.to_string())?;
    ctx.channel_builder(topic)
        .schema(Schema::new(name, "jsonschema", data))
        .message_encoding("json")
        .build_raw()
        .map_err(|e| format!("Foxglove channel {topic}: {e}"))
}

/// The Foxglove server, listening; `publish` starts feeding it.
pub struct FoxgloveServer {
    handle: WebSocketServerHandle,
    addr: SocketAddr,
    channels: Arc<Channels>,
    log_subscribers: watch::Receiver<usize>,
    /// The channels live in it; kept for as long as the server.
    _context: Arc<Context>,
}

impl std::fmt::Debug for FoxgloveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FoxgloveServer")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

impl FoxgloveServer {
    /// Binds `addr` (port 0 picks a free one) and declares the channels.
    /// Runs on the current tokio runtime.
    pub async fn start(addr: SocketAddr) -> Result<Self, String> {
        let ctx = Context::new();
        let fix = schemas::foxglove_location_fix;
        let channels = Channels {
            telemetry: channel(
                &ctx,
                topics::TELEMETRY,
                "comeback.Telemetry",
                schemas::telemetry(),
            )?,
            log: channel(&ctx, topics::LOG, "foxglove.Log", schemas::foxglove_log())?,
            estimate: channel(&ctx, topics::ESTIMATE, "foxglove.LocationFix", fix())?,
            beacon: channel(&ctx, topics::BEACON, "foxglove.LocationFix", fix())?,
            truth: channel(&ctx, topics::TRUTH, "foxglove.LocationFix", fix())?,
            summary: channel(
                &ctx,
                topics::SUMMARY,
                "comeback.Summary",
                schemas::summary(),
            )?,
        };
        let (subs_tx, log_subscribers) = watch::channel(0);
        // The crate joins host and port as `{host}:{port}`.
        let host = match addr {
            SocketAddr::V4(a) => a.ip().to_string(),
            SocketAddr::V6(a) => format!("[{}]", a.ip()),
        };
        let handle = ctx
            .websocket_server()
            .name("comeback")
            .bind(host, addr.port())
            .listener(Arc::new(LogSubscribers(subs_tx)))
            .start()
            .await
            .map_err(|e| format!("--foxglove-bind {addr}: {e}"))?;
        let addr = SocketAddr::new(addr.ip(), handle.port());
        Ok(Self {
            handle,
            addr,
            channels: Arc::new(channels),
            log_subscribers,
            _context: ctx,
        })
    }

    /// The address listened on (the port picked when 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// `ws://HOST:PORT`, for Foxglove's "Open connection".
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// Feeds the channels from the running mission, on a task of its own.
    pub fn publish(&self, live: &Live) -> tokio::task::JoinHandle<()> {
        tokio::spawn(publish(
            self.channels.clone(),
            live.clone(),
            self.log_subscribers.clone(),
        ))
    }

    /// Closes the connections and stops listening.
    pub fn stop(self) {
        drop(self.handle.stop());
    }
}

/// The next run-log record, or never without a subscription.
async fn next_record(
    logs: &mut Option<broadcast::Receiver<Arc<Value>>>,
) -> Result<Arc<Value>, broadcast::error::RecvError> {
    match logs {
        Some(rx) => rx.recv().await,
        None => std::future::pending().await,
    }
}

fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Logs `value` as JSON on `ch` at `ns`, when anyone subscribes.
fn put(ch: &RawChannel, ns: u64, value: &impl serde::Serialize) {
    if !ch.has_sinks() {
        return;
    }
    if let Ok(data) = serde_json::to_vec(value) {
        ch.log_with_meta(&data, PartialMetadata::with_log_time(ns));
    }
}

/// The beacon's last fix sent, so a position held between readings goes
/// out once.
type BeaconFix = (f64, f64, f64);

fn telemetry(ch: &Channels, t: &Telemetry, last_beacon: &mut Option<BeaconFix>) {
    // Live messages carry the wall clock when the loop published them
    // (the run record stamps its start plus mission time instead).
    let ns = if t.published_unix_ms > 0.0 {
        (t.published_unix_ms * 1e6) as u64
    } else {
        now_ns()
    };
    put(&ch.telemetry, ns, t);
    if let Some(r) = &t.rover {
        if ch.estimate.has_sinks() {
            put(
                &ch.estimate,
                ns,
                &sink::location_fix(ns, "estimate", r.lat, r.lon, 0.0),
            );
        }
    }
    if let (Some(lat), Some(lon)) = (t.beacon.lat, t.beacon.lon) {
        let fix = (lat, lon, t.beacon.alt_m.unwrap_or(0.0));
        if *last_beacon != Some(fix) {
            *last_beacon = Some(fix);
            if ch.beacon.has_sinks() {
                put(
                    &ch.beacon,
                    ns,
                    &sink::location_fix(ns, "beacon", fix.0, fix.1, fix.2),
                );
            }
        }
    }
    if let Some([lat, lon]) = t.sim.as_ref().and_then(|s| s.rover) {
        if ch.truth.has_sinks() {
            put(
                &ch.truth,
                ns,
                &sink::location_fix(ns, "sim_truth", lat, lon, 0.0),
            );
        }
    }
}

async fn publish(ch: Arc<Channels>, live: Live, mut log_subscribers: watch::Receiver<usize>) {
    let mut telemetry_rx = live.telemetry.clone();
    let mut run = live.run.clone();
    let (mut telemetry_open, mut run_open) = (true, true);
    let mut logs: Option<broadcast::Receiver<Arc<Value>>> = None;
    let mut last_beacon = None;
    loop {
        tokio::select! {
            changed = telemetry_rx.changed(), if telemetry_open => match changed {
                Ok(()) => {
                    let t = telemetry_rx.borrow_and_update().clone();
                    telemetry(&ch, &t, &mut last_beacon);
                }
                // The mission has ended: nothing more comes.
                Err(_) => telemetry_open = false,
            },
            changed = run.changed(), if run_open => match changed {
                Ok(()) => {
                    let summary = run.borrow_and_update().summary.clone();
                    if let Some(s) = summary {
                        put(&ch.summary, now_ns(), &*s);
                        run_open = false;
                    }
                }
                Err(_) => run_open = false,
            },
            changed = log_subscribers.changed() => {
                if changed.is_err() {
                    // The server is gone.
                    return;
                }
                let wanted = *log_subscribers.borrow_and_update() > 0;
                if wanted && logs.is_none() {
                    logs = Some(live.logs.subscribe());
                } else if !wanted {
                    logs = None;
                }
            },
            record = next_record(&mut logs) => match record {
                Ok(r) => {
                    let ns = now_ns();
                    put(&ch.log, ns, &sink::log_message(&r, ns));
                }
                // A slow reader skips ahead, as the console's does.
                Err(broadcast::error::RecvError::Lagged(_)) => {}
                Err(broadcast::error::RecvError::Closed) => logs = None,
            },
        }
    }
}
