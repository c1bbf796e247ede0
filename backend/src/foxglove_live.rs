//! The running mission live in Foxglove (`--foxglove-bind`): every channel
//! of the run record, with its schema and JSON encoding, on the Foxglove
//! WebSocket protocol (the `foxglove` crate's server, subprotocol
//! `foxglove.sdk.v1`), so the Foxglove app shows the running rover as it
//! would show its run.mcap. Messages carry the record's log times (the
//! run's start on the wall clock plus mission time).
//!
//! The data are the console's: the telemetry `watch`, the run-log and tick
//! `broadcast`s of [`Live`] and the camera feed. Two tasks of their own
//! read them and log to the channels; the crate queues each client's
//! messages and drops the oldest when a client falls behind, so nothing
//! here waits for a client, and the control loop only ever does a
//! non-blocking send. A channel no client subscribes to costs nothing (not
//! even its JSON); the run log, the ticks (controller input and output, the
//! raw GPS fix) and the camera are only asked for while a client subscribes
//! to them (the loop copies records, builds ticks and captures frames only
//! when someone wants them).
//!
//! The protocol's handshake carries no token, and the crate's server has
//! no hook to refuse a client (its listener hears of a connection after
//! the fact, without its address): hence loopback only unless the operator
//! says otherwise (`check_bind`).

use crate::camera::{CameraFeed, Variant};
use crate::live::Live;
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{Context, PartialMetadata, RawChannel, Schema, WebSocketServerHandle};
use rover::controller::telemetry::Telemetry;
use rover::record::{log_time_ns, schemas, sink, topics, RecordedTick};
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

/// How many clients subscribe to the channels that cost something to
/// feed (the crate tells the listener): `/log` (the loop copies its records
/// only while someone listens), the tick channels (`/controller/input`,
/// `/controller/output`, `/position/gps`: the loop builds them only while
/// someone listens) and `/camera/jpeg` (frames are captured and encoded
/// only while someone watches).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct Subscribed {
    log: usize,
    ticks: usize,
    camera: usize,
}

impl Subscribed {
    fn count(&mut self, topic: &str) -> Option<&mut usize> {
        match topic {
            topics::LOG => Some(&mut self.log),
            topics::INPUT | topics::OUTPUT | topics::GPS => Some(&mut self.ticks),
            topics::CAMERA => Some(&mut self.camera),
            _ => None,
        }
    }
}

struct Subscribers(watch::Sender<Subscribed>);

impl ServerListener for Subscribers {
    fn on_subscribe(&self, _client: Client, channel: ChannelView) {
        self.0.send_if_modified(|s| match s.count(channel.topic()) {
            Some(n) => {
                *n += 1;
                true
            }
            None => false,
        });
    }

    fn on_unsubscribe(&self, _client: Client, channel: ChannelView) {
        self.0.send_if_modified(|s| match s.count(channel.topic()) {
            Some(n) => {
                *n = n.saturating_sub(1);
                true
            }
            None => false,
        });
    }
}

/// The channels served, each as the run record declares it.
struct Channels {
    input: Arc<RawChannel>,
    output: Arc<RawChannel>,
    telemetry: Arc<RawChannel>,
    log: Arc<RawChannel>,
    camera: Arc<RawChannel>,
    estimate: Arc<RawChannel>,
    gps: Arc<RawChannel>,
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
    subscribed: watch::Receiver<Subscribed>,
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
            input: channel(
                &ctx,
                topics::INPUT,
                "comeback.ControllerInput",
                schemas::controller_input(),
            )?,
            output: channel(
                &ctx,
                topics::OUTPUT,
                "comeback.ControllerOutput",
                schemas::controller_output(),
            )?,
            telemetry: channel(
                &ctx,
                topics::TELEMETRY,
                "comeback.Telemetry",
                schemas::telemetry(),
            )?,
            log: channel(&ctx, topics::LOG, "foxglove.Log", schemas::foxglove_log())?,
            camera: channel(
                &ctx,
                topics::CAMERA,
                "foxglove.CompressedImage",
                schemas::foxglove_compressed_image(),
            )?,
            estimate: channel(&ctx, topics::ESTIMATE, "foxglove.LocationFix", fix())?,
            gps: channel(&ctx, topics::GPS, "foxglove.LocationFix", fix())?,
            beacon: channel(&ctx, topics::BEACON, "foxglove.LocationFix", fix())?,
            truth: channel(&ctx, topics::TRUTH, "foxglove.LocationFix", fix())?,
            summary: channel(
                &ctx,
                topics::SUMMARY,
                "comeback.Summary",
                schemas::summary(),
            )?,
        };
        let (subs_tx, subscribed) = watch::channel(Subscribed::default());
        // The crate joins host and port as `{host}:{port}`.
        let host = match addr {
            SocketAddr::V4(a) => a.ip().to_string(),
            SocketAddr::V6(a) => format!("[{}]", a.ip()),
        };
        let handle = ctx
            .websocket_server()
            .name("comeback")
            .bind(host, addr.port())
            .listener(Arc::new(Subscribers(subs_tx)))
            .start()
            .await
            .map_err(|e| format!("--foxglove-bind {addr}: {e}"))?;
        let addr = SocketAddr::new(addr.ip(), handle.port());
        Ok(Self {
            handle,
            addr,
            channels: Arc::new(channels),
            subscribed,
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

    /// Feeds the channels from the running mission, on tasks of their own:
    /// one for the telemetry, ticks, log and summary, one for the camera,
    /// which takes the console's camera feed (`camera`) at most
    /// `frame_rate_hz` frames a mission second, as the record keeps them
    /// (0: no frames).
    pub fn publish(
        &self,
        live: &Live,
        camera: &CameraFeed,
        frame_rate_hz: f64,
    ) -> tokio::task::JoinHandle<()> {
        tokio::spawn(frames(
            self.channels.clone(),
            live.clone(),
            camera.clone(),
            self.subscribed.clone(),
            frame_rate_hz,
        ));
        tokio::spawn(publish(
            self.channels.clone(),
            live.clone(),
            self.subscribed.clone(),
        ))
    }

    /// Closes the connections and stops listening.
    pub fn stop(self) {
        drop(self.handle.stop());
    }
}

/// The next message of a broadcast, or never without a subscription.
async fn next_of<T: Clone>(
    rx: &mut Option<broadcast::Receiver<T>>,
) -> Result<T, broadcast::error::RecvError> {
    match rx {
        Some(rx) => rx.recv().await,
        None => std::future::pending().await,
    }
}

fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// The log time of mission time `t`: the run record's (its start on the
/// wall clock plus mission time), so a live message and the same message
/// in run.mcap carry the same time. Before the run has said when it
/// started (nothing of it has been published yet), the wall clock.
fn log_time(live: &Live, t: f64) -> u64 {
    match live.run.borrow().start_unix_ns {
        Some(start) => log_time_ns(start, t),
        None => now_ns(),
    }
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

fn telemetry(ch: &Channels, ns: u64, t: &Telemetry, last_beacon: &mut Option<BeaconFix>) {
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

/// One tick's input, decision and raw GPS fix, as the record writes them.
fn tick(ch: &Channels, ns: u64, tick: &RecordedTick) {
    put(&ch.input, ns, &tick.input);
    put(&ch.output, ns, &tick.decision);
    if let Some(g) = &tick.input.sensors.gps {
        if ch.gps.has_sinks() {
            let p = g.value.position;
            put(
                &ch.gps,
                ns,
                &sink::location_fix(ns, "gps", p.lat, p.lon, g.value.alt_m),
            );
        }
    }
}

async fn publish(ch: Arc<Channels>, live: Live, mut subscribed: watch::Receiver<Subscribed>) {
    let mut telemetry_rx = live.telemetry.clone();
    let mut run = live.run.clone();
    let (mut telemetry_open, mut run_open) = (true, true);
    let mut logs: Option<broadcast::Receiver<Arc<Value>>> = None;
    let mut ticks: Option<broadcast::Receiver<Arc<RecordedTick>>> = None;
    let mut last_beacon = None;
    loop {
        tokio::select! {
            changed = telemetry_rx.changed(), if telemetry_open => match changed {
                Ok(()) => {
                    let t = telemetry_rx.borrow_and_update().clone();
                    telemetry(&ch, log_time(&live, t.t), &t, &mut last_beacon);
                }
                // The mission has ended: nothing more comes.
                Err(_) => telemetry_open = false,
            },
            changed = run.changed(), if run_open => match changed {
                Ok(()) => {
                    let summary = run.borrow_and_update().summary.clone();
                    if let Some(s) = summary {
                        put(&ch.summary, log_time(&live, s.mission_time_s), &*s);
                        run_open = false;
                    }
                }
                Err(_) => run_open = false,
            },
            changed = subscribed.changed() => {
                if changed.is_err() {
                    // The server is gone.
                    return;
                }
                let now = *subscribed.borrow_and_update();
                if now.log > 0 && logs.is_none() {
                    logs = Some(live.logs.subscribe());
                } else if now.log == 0 {
                    logs = None;
                }
                if now.ticks > 0 && ticks.is_none() {
                    ticks = Some(live.ticks.subscribe());
                } else if now.ticks == 0 {
                    ticks = None;
                }
            },
            record = next_of(&mut logs) => match record {
                Ok(r) => {
                    let ns = log_time(&live, r["t"].as_f64().unwrap_or(0.0));
                    put(&ch.log, ns, &sink::log_message(&r, ns));
                }
                // A slow reader skips ahead, as the console's does.
                Err(broadcast::error::RecvError::Lagged(_)) => {}
                Err(broadcast::error::RecvError::Closed) => logs = None,
            },
            t = next_of(&mut ticks) => match t {
                Ok(t) => tick(&ch, log_time(&live, t.input.t), &t),
                Err(broadcast::error::RecvError::Lagged(_)) => {}
                Err(broadcast::error::RecvError::Closed) => ticks = None,
            },
        }
    }
}

/// The camera channel: while a client subscribes, the console's camera
/// feed is asked for frames (as an open MJPEG stream asks) and its plain
/// JPEGs, already encoded on the feed's own blocking thread, go out at most
/// `rate` a mission second. Base64 and JSON of a frame (tens of KB) are
/// made on a blocking thread too, never on the async workers. Nobody
/// subscribed: no demand, nothing encoded.
async fn frames(
    ch: Arc<Channels>,
    live: Live,
    camera: CameraFeed,
    mut subscribed: watch::Receiver<Subscribed>,
    rate: f64,
) {
    if !(rate.is_finite() && rate > 0.0) {
        return;
    }
    loop {
        if subscribed.wait_for(|s| s.camera > 0).await.is_err() {
            return;
        }
        let _demand = camera.demand.stream();
        let mut feed = camera.subscribe(Variant::Plain);
        feed.mark_unchanged();
        let mut last: Option<f64> = None;
        loop {
            tokio::select! {
                changed = subscribed.changed() => {
                    if changed.is_err() {
                        return;
                    }
                    if subscribed.borrow_and_update().camera == 0 {
                        break;
                    }
                },
                changed = feed.changed() => {
                    if changed.is_err() {
                        return;
                    }
                    let Some(frame) = feed.borrow_and_update().clone() else {
                        continue;
                    };
                    // The record's rule: a frame at least 1/rate after the
                    // last one kept (a stamp going back is a new run).
                    let due = last.is_none_or(|l| {
                        frame.stamp < l || frame.stamp - l >= 1.0 / rate - 1e-9
                    });
                    if !due {
                        continue;
                    }
                    last = Some(frame.stamp);
                    let ns = log_time(&live, frame.stamp);
                    let ch = ch.clone();
                    let _ = tokio::task::spawn_blocking(move || {
                        put(&ch.camera, ns, &sink::compressed_image(ns, &frame.jpeg));
                    })
                    .await;
                },
            }
        }
    }
}
