//! The running mission as the server sees it: the control loop on its own
//! thread, publishing the latest telemetry through a `watch` (slow viewers
//! only ever miss frames), run-log records through a bounded `broadcast`,
//! and taking commands from a channel it drains at the top of each tick.
//! Camera frames for watchers leave it the same way (a `watch` of the
//! latest processed frame, asked for through an atomic demand flag), and so
//! does the blobfinder's calibration. Nothing here can block a tick: every
//! send is non-blocking.

use crate::camera::{FrameDemand, PublishedView};
use crate::command_gate::CommandGate;
use rover::controller::config::RoverConfig;
use rover::controller::telemetry::Telemetry;
use rover::mission::{self, ConfigReport, MissionCommand, MissionHooks, RunOptions, Summary};
use rover::record::RecordedTick;
use rover::runlog::LogTap;
use rover::sim::Scenario;
use rover::vision::{CalibrationState, VisionView};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use tokio::sync::{broadcast, watch};

/// How many log records a slow WebSocket client may fall behind before it
/// skips ahead.
const LOG_BUFFER: usize = 1024;

/// How many ticks (input and decision) a slow relay may fall behind.
const TICK_BUFFER: usize = 256;

/// Facts about the current run for the API.
#[derive(Debug, Clone, Default)]
pub struct RunInfo {
    pub id: Option<String>,
    pub log_path: Option<PathBuf>,
    pub config: Option<Arc<ConfigReport>>,
    pub summary: Option<Arc<Summary>>,
    pub error: Option<String>,
    /// The wall clock at mission time 0, ns since the Unix epoch: the run
    /// record's log times are this plus mission time.
    pub start_unix_ns: Option<u64>,
}

/// The server's handle on the mission thread. Cheap to clone.
#[derive(Debug, Clone)]
pub struct Live {
    pub telemetry: watch::Receiver<Arc<Telemetry>>,
    /// Every run-log record (viewers subscribe only when they want logs, so
    /// a record wakes no one who does not).
    pub logs: broadcast::Sender<Arc<Value>>,
    /// The few records every viewer hears about (see `is_event`).
    pub events: broadcast::Sender<Arc<Value>>,
    /// Each tick's controller input and decision, built only while someone
    /// subscribes (the Foxglove relay does, while a client wants them).
    pub ticks: broadcast::Sender<Arc<RecordedTick>>,
    pub run: watch::Receiver<RunInfo>,
    /// The latest camera frame processed while someone watched.
    pub frames: watch::Receiver<Option<Arc<PublishedView>>>,
    /// The camera blobfinder's calibration (None without one).
    pub calibration: watch::Receiver<Option<Arc<CalibrationState>>>,
    /// Whether anyone watches the camera; the loop reads it every tick.
    pub frame_demand: Arc<FrameDemand>,
    commands: mpsc::Sender<MissionCommand>,
    /// What the commands sent so far leave the loop in (see `command_gate`).
    gate: Arc<Mutex<CommandGate>>,
}

/// Why a command was not queued.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refused {
    /// The mission has ended (or never started).
    Ended,
    /// The command does not apply now; the reason says why.
    NotNow(&'static str),
}

impl Live {
    /// Sends a command to the loop. False when the loop has ended.
    pub fn command(&self, cmd: MissionCommand) -> bool {
        self.command_checked(cmd).is_ok()
    }

    /// Sends a command that applies now; refuses one that would do nothing
    /// (start while running, resume while the E-STOP is latched).
    pub fn command_checked(&self, cmd: MissionCommand) -> Result<(), Refused> {
        let mut gate = self.gate.lock().unwrap_or_else(|e| e.into_inner());
        if self.run.borrow().summary.is_some() {
            return Err(Refused::Ended);
        }
        let next = gate.apply(&cmd).map_err(Refused::NotNow)?;
        // Sent under the lock: the loop sees commands in the gate's order.
        self.commands.send(cmd).map_err(|_| Refused::Ended)?;
        *gate = next;
        Ok(())
    }

    /// The mission waits for Start (`--wait-for-start`) or runs at once.
    pub fn set_wait_for_start(&self, wait: bool) {
        *self.gate.lock().unwrap_or_else(|e| e.into_inner()) = CommandGate::new(wait);
    }

    /// A handle with no mission behind it yet: `spawn_loop` starts from one
    /// and hands its ends to the loop; router tests and benchmarks use it bare.
    pub fn idle() -> (Self, LiveEnds) {
        let (telemetry_tx, telemetry) = watch::channel(Arc::new(initial_telemetry()));
        let (logs, _) = broadcast::channel(LOG_BUFFER);
        let (events, _) = broadcast::channel(LOG_BUFFER);
        let (ticks, _) = broadcast::channel(TICK_BUFFER);
        let (run_tx, run) = watch::channel(RunInfo::default());
        let (frames_tx, frames) = watch::channel(None);
        let (calibration_tx, calibration) = watch::channel(None);
        let frame_demand = Arc::new(FrameDemand::default());
        let (commands, commands_rx) = mpsc::channel();
        let live = Self {
            telemetry,
            logs: logs.clone(),
            events: events.clone(),
            ticks: ticks.clone(),
            run,
            frames,
            calibration,
            frame_demand: frame_demand.clone(),
            commands,
            gate: Arc::new(Mutex::new(CommandGate::new(true))),
        };
        let ends = LiveEnds {
            telemetry: telemetry_tx,
            logs,
            events,
            ticks,
            run: run_tx,
            frames: frames_tx,
            calibration: calibration_tx,
            frame_demand,
            commands: commands_rx,
        };
        (live, ends)
    }
}

fn initial_telemetry() -> Telemetry {
    Telemetry {
        mission_state: rover::controller::telemetry::MissionState::Starting,
        ..Telemetry::default()
    }
}

/// The loop's ends of the channels: the `MissionHooks` of a served run.
#[derive(Debug)]
pub struct LiveEnds {
    pub telemetry: watch::Sender<Arc<Telemetry>>,
    pub logs: broadcast::Sender<Arc<Value>>,
    pub events: broadcast::Sender<Arc<Value>>,
    pub ticks: broadcast::Sender<Arc<RecordedTick>>,
    pub run: watch::Sender<RunInfo>,
    pub frames: watch::Sender<Option<Arc<PublishedView>>>,
    pub calibration: watch::Sender<Option<Arc<CalibrationState>>>,
    pub frame_demand: Arc<FrameDemand>,
    pub commands: mpsc::Receiver<MissionCommand>,
}

impl MissionHooks for LiveEnds {
    fn run_started(&mut self, run_id: &str, log_path: &Path) {
        self.run.send_modify(|r| {
            r.id = Some(run_id.to_string());
            r.log_path = Some(log_path.to_path_buf());
        });
    }

    fn time_zero(&mut self, start_unix_ns: u64) {
        self.run
            .send_modify(|r| r.start_unix_ns = Some(start_unix_ns));
    }

    fn commands(&mut self) -> Vec<MissionCommand> {
        self.commands.try_iter().collect()
    }

    fn wants_telemetry(&self) -> bool {
        true
    }

    fn publish(&mut self, telemetry: Telemetry) {
        self.telemetry.send_replace(Arc::new(telemetry));
    }

    fn wants_ticks(&self) -> bool {
        self.ticks.receiver_count() > 0
    }

    fn publish_tick(&mut self, tick: Arc<RecordedTick>) {
        // Never blocks; a receiver that falls behind skips ahead.
        let _ = self.ticks.send(tick);
    }

    fn log_tap(&self) -> Option<LogTap> {
        let (logs, events) = (self.logs.clone(), self.events.clone());
        // `send` on a broadcast never blocks; with no receivers it just
        // fails, and then the record is not even copied.
        Some(Arc::new(move |record: &Value| {
            let event = is_event(record);
            if logs.receiver_count() == 0 && !(event && events.receiver_count() > 0) {
                return;
            }
            let record = Arc::new(record.clone());
            if event {
                let _ = events.send(record.clone());
            }
            if logs.receiver_count() > 0 {
                let _ = logs.send(record);
            }
        }))
    }

    fn finished(&mut self, summary: &Summary) {
        let summary = Arc::new(summary.clone());
        self.run.send_modify(|r| r.summary = Some(summary));
    }

    fn configured(&mut self, config: &ConfigReport) {
        let config = Arc::new(config.clone());
        self.run.send_modify(|r| r.config = Some(config));
    }

    fn wants_frames(&self) -> bool {
        self.frame_demand.wanted()
    }

    fn publish_frame(&mut self, view: VisionView) {
        let published = PublishedView {
            view,
            at: std::time::Instant::now(),
        };
        self.frames.send_replace(Some(Arc::new(published)));
    }

    fn calibration(&mut self, state: &CalibrationState) {
        self.calibration.send_replace(Some(Arc::new(state.clone())));
    }
}

/// Records every viewer should hear about, subscribed or not: warnings,
/// errors and the mission's turning points (`rover::event::Event`, named
/// in the record's `event` field; the message's wording does not matter).
pub fn is_event(record: &Value) -> bool {
    let level = record["level"].as_str().unwrap_or("");
    matches!(level, "warn" | "error")
        || record["event"]
            .as_str()
            .is_some_and(|e| rover::event::Event::from_name(e).is_some())
}

/// Serialises each new snapshot once, for every viewer to share: a
/// hundred viewers cost one `to_string` per tick, not a hundred.
pub fn spawn_telemetry_json(live: &Live) -> watch::Receiver<Arc<str>> {
    let mut rx = live.telemetry.clone();
    let first: Arc<str> = serde_json::to_string(&**rx.borrow_and_update())
        .unwrap_or_default()
        .into();
    let (tx, out) = watch::channel(first);
    tokio::spawn(async move {
        while rx.changed().await.is_ok() {
            let t = rx.borrow_and_update().clone();
            let json: Arc<str> = match serde_json::to_string(&*t) {
                Ok(s) => s.into(),
                Err(_) => continue,
            };
            if tx.send(json).is_err() {
                return;
            }
        }
        // The mission ended: keep the last snapshot on offer, so viewers
        // (and ones who connect later) still see how it ended.
        tx.closed().await;
    });
    out
}

/// The control loop outranks the server: a real-time (FIFO) thread where
/// the system allows it (root, or CAP_SYS_NICE, as on the rover), else the
/// highest normal priority it may take. Serving a hundred browsers must
/// never preempt a tick.
fn raise_priority() {
    use thread_priority::{
        set_thread_priority_and_policy, thread_native_id, RealtimeThreadSchedulePolicy,
        ThreadPriority, ThreadSchedulePolicy,
    };
    let fifo = ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo);
    let realtime =
        ThreadPriority::from_posix(thread_priority::ScheduleParams { sched_priority: 10 });
    match set_thread_priority_and_policy(thread_native_id(), realtime, fifo) {
        Ok(()) => eprintln!("comeback: control loop runs at real-time priority"),
        Err(_) => {
            if thread_priority::set_current_thread_priority(ThreadPriority::Max).is_err() {
                eprintln!("comeback: could not raise the control loop's priority; it runs at normal priority");
            }
        }
    }
}

/// Starts a mission on the real rover's devices on its own thread.
pub fn spawn_hardware(
    mission: mission::HardwareMission,
    config: RoverConfig,
    opts: RunOptions,
) -> std::io::Result<(Live, std::thread::JoinHandle<()>)> {
    spawn_loop(true, opts.wait_for_start, move |ends| {
        mission::run_hardware_with(&mission, &config, &opts, ends).map(|_| ())
    })
}

/// Runs `body` on the control-loop thread (at raised priority when the
/// loop keeps to real time); a failure to start the mission is kept for
/// `/api/config` and printed.
fn spawn_loop(
    paced: bool,
    wait_for_start: bool,
    body: impl FnOnce(&mut LiveEnds) -> Result<(), mission::MissionError> + Send + 'static,
) -> std::io::Result<(Live, std::thread::JoinHandle<()>)> {
    let (live, mut ends) = Live::idle();
    live.set_wait_for_start(wait_for_start);
    let handle = std::thread::Builder::new()
        .name("control-loop".into())
        .spawn(move || {
            if paced {
                raise_priority();
            }
            if let Err(e) = body(&mut ends) {
                let msg = e.to_string();
                eprintln!("comeback: mission failed to start: {msg}");
                ends.run.send_modify(|r| r.error = Some(msg));
            }
        })?;
    Ok((live, handle))
}

/// Starts a simulated mission on its own thread.
pub fn spawn_sim(
    scenario: Scenario,
    config: RoverConfig,
    opts: RunOptions,
) -> std::io::Result<(Live, std::thread::JoinHandle<()>)> {
    spawn_loop(
        opts.pace.is_some() && opts.stepper.is_none(),
        opts.wait_for_start,
        move |ends| mission::run_sim_with(&scenario, &config, &opts, ends).map(|_| ()),
    )
}
