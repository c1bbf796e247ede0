//! The running mission as the server sees it: the control loop on its own
//! thread, publishing the latest telemetry through a `watch` (slow viewers
//! only ever miss frames), run-log records through a bounded `broadcast`,
//! and taking commands from a channel it drains at the top of each tick.
//! Nothing here can block a tick: every send is non-blocking.

use rover::controller::config::RoverConfig;
use rover::controller::telemetry::Telemetry;
use rover::mission::{self, ConfigReport, MissionCommand, MissionHooks, SimOptions, Summary};
use rover::runlog::LogTap;
use rover::sim::Scenario;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::sync::Arc;
use tokio::sync::{broadcast, watch};

/// How many log records a slow WebSocket client may fall behind before it
/// skips ahead.
const LOG_BUFFER: usize = 1024;

/// Facts about the current run for the API.
#[derive(Debug, Clone, Default)]
pub struct RunInfo {
    pub id: Option<String>,
    pub log_path: Option<PathBuf>,
    pub config: Option<Arc<ConfigReport>>,
    pub summary: Option<Arc<Summary>>,
    pub error: Option<String>,
}

/// The server's handle on the mission thread. Cheap to clone.
#[derive(Debug, Clone)]
pub struct Live {
    pub telemetry: watch::Receiver<Arc<Telemetry>>,
    pub logs: broadcast::Sender<Arc<Value>>,
    pub run: watch::Receiver<RunInfo>,
    commands: mpsc::Sender<MissionCommand>,
}

impl Live {
    /// Sends a command to the loop. False when the loop has ended.
    pub fn command(&self, cmd: MissionCommand) -> bool {
        self.run.borrow().summary.is_none() && self.commands.send(cmd).is_ok()
    }

    /// A handle with no mission behind it (router tests, `--no-mission`).
    pub fn idle() -> (Self, LiveEnds) {
        let (telemetry_tx, telemetry) = watch::channel(Arc::new(initial_telemetry()));
        let (logs, _) = broadcast::channel(LOG_BUFFER);
        let (run_tx, run) = watch::channel(RunInfo::default());
        let (commands, commands_rx) = mpsc::channel();
        let live = Self {
            telemetry,
            logs: logs.clone(),
            run,
            commands,
        };
        (
            live,
            LiveEnds {
                telemetry: telemetry_tx,
                logs,
                run: run_tx,
                commands: commands_rx,
            },
        )
    }
}

fn initial_telemetry() -> Telemetry {
    Telemetry {
        mission_state: "starting".into(),
        ..Telemetry::default()
    }
}

/// The loop's ends of the channels: the `MissionHooks` of a served run.
#[derive(Debug)]
pub struct LiveEnds {
    pub telemetry: watch::Sender<Arc<Telemetry>>,
    pub logs: broadcast::Sender<Arc<Value>>,
    pub run: watch::Sender<RunInfo>,
    pub commands: mpsc::Receiver<MissionCommand>,
}

impl MissionHooks for LiveEnds {
    fn run_started(&mut self, run_id: &str, log_path: &Path) {
        self.run.send_modify(|r| {
            r.id = Some(run_id.to_string());
            r.log_path = Some(log_path.to_path_buf());
        });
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

    fn log_tap(&self) -> Option<LogTap> {
        let logs = self.logs.clone();
        // `send` on a broadcast never blocks; with no receivers it just fails.
        Some(Arc::new(move |record: &Value| {
            let _ = logs.send(Arc::new(record.clone()));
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
}

/// Starts a simulated mission on its own thread.
pub fn spawn_sim(
    scenario: Scenario,
    config: RoverConfig,
    opts: SimOptions,
) -> std::io::Result<(Live, std::thread::JoinHandle<()>)> {
    let (live, mut ends) = Live::idle();
    let handle = std::thread::Builder::new()
        .name("control-loop".into())
        .spawn(move || {
            if let Err(e) = mission::run_sim_with(&scenario, &config, &opts, &mut ends) {
                let msg = e.to_string();
                eprintln!("comeback: mission failed to start: {msg}");
                ends.run.send_modify(|r| r.error = Some(msg));
            }
        })?;
    Ok((live, handle))
}
