//! Serving a mission: `comeback sim` without `--headless` (paced to
//! `--speed` times real time) and `comeback run` (the real rover, in real
//! time). The mission runs on its control-loop thread and the ground
//! station is served beside it. Prints `console: http://HOST:PORT/?token=TOKEN`
//! once listening; keeps serving after the mission ends, until Ctrl-C.

use crate::sim_cmd::{print_summary, SimArgs};
use crate::Exit;
use axum::serve::ListenerExt;
use backend::live;
use backend::{app, AppState};
use rover::controller::config::RoverConfig;
use rover::mission::{HardwareMission, MissionCommand, SimOptions};
use rover::sim::Scenario;
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

/// What to serve.
pub enum Served {
    Sim(Box<Scenario>),
    Hardware(HardwareMission),
}

/// The command-line options of the ground-station server, shared by
/// `sim` and `run`.
#[derive(Debug, Clone, clap::Args)]
pub struct ServerArgs {
    /// Where the console is served; port 0 picks a free one.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub bind: String,
    /// The console's access token (default: COMEBACK_TOKEN, else a random one).
    #[arg(long, env = "COMEBACK_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
    /// Serve the console from this folder instead of the copy built in.
    #[arg(long)]
    pub web_dir: Option<PathBuf>,
    /// The map files the ground station lists and edits.
    #[arg(long, default_value = "maps")]
    pub maps_dir: PathBuf,
    /// The calibration page's profiles (`<name>.toml`).
    #[arg(long, default_value = "calibration")]
    pub calibration_dir: PathBuf,
    /// Camera frames a mission second kept in run.mcap (0: none).
    #[arg(long, default_value_t = 2.0)]
    pub record_fps: f64,
}

impl ServerArgs {
    /// How the run record is written (`--record-fps`).
    pub fn record_options(&self) -> Result<rover::record::RecordOptions, String> {
        if !(self.record_fps.is_finite() && (0.0..=30.0).contains(&self.record_fps)) {
            return Err(format!(
                "--record-fps {}: must be between 0 and 30",
                self.record_fps
            ));
        }
        Ok(rover::record::RecordOptions {
            frame_rate_hz: self.record_fps,
            ..Default::default()
        })
    }
}

/// The serving side of `sim` and `run`.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    pub server: ServerArgs,
    pub runs_dir: PathBuf,
    pub json: bool,
    pub speed: f64,
    pub seed: Option<u64>,
    pub log_level: tracing::Level,
    pub wait_for_start: bool,
}

impl ServeOptions {
    pub fn from_sim(args: &SimArgs) -> Self {
        Self {
            server: args.server.clone(),
            runs_dir: args.runs_dir.clone(),
            json: args.json,
            speed: args.speed.unwrap_or(1.0),
            seed: args.seed,
            log_level: args.log_level,
            wait_for_start: args.wait_for_start,
        }
    }
}

pub fn serve_sim(scenario: Scenario, config: RoverConfig, args: SimArgs) -> Exit {
    serve_blocking(
        Served::Sim(Box::new(scenario)),
        config,
        ServeOptions::from_sim(&args),
    )
}

pub fn serve_blocking(served: Served, config: RoverConfig, args: ServeOptions) -> Exit {
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(r) => r,
        Err(e) => return Exit::BadInput(format!("cannot start the server runtime: {e}")),
    };
    runtime.block_on(serve(served, config, args))
}

async fn serve(served: Served, config: RoverConfig, args: ServeOptions) -> Exit {
    let listener = match tokio::net::TcpListener::bind(&args.server.bind).await {
        Ok(l) => l,
        Err(e) => return Exit::BadInput(format!("--bind {}: {e}", args.server.bind)),
    };
    let addr = match listener.local_addr() {
        Ok(a) => a,
        Err(e) => return Exit::BadInput(format!("--bind {}: {e}", args.server.bind)),
    };
    let token = args
        .server
        .token
        .clone()
        .unwrap_or_else(backend::api::auth::new_token);
    if !token
        .bytes()
        .all(|b| b.is_ascii_graphic() && b != b';' && b != b',')
        || token.len() < 8
    {
        return Exit::BadInput(
            "--token: use at least 8 printable characters, without ';' or ','".into(),
        );
    }
    let speed = args.speed;
    let record = match args.server.record_options() {
        Ok(r) => r,
        Err(e) => return Exit::BadInput(e),
    };
    let opts = SimOptions {
        seed: args.seed,
        runs_dir: args.runs_dir.clone(),
        log_level: args.log_level,
        pace: Some(speed),
        wait_for_start: args.wait_for_start,
        record,
    };
    let spawned = match served {
        Served::Hardware(_) if speed != 1.0 => {
            return Exit::BadInput("a real rover runs in real time only".into())
        }
        Served::Sim(scenario) => live::spawn_sim(*scenario, config, opts),
        Served::Hardware(mission) => live::spawn_hardware(mission, config, opts),
    };
    let (live, handle) = match spawned {
        Ok(v) => v,
        Err(e) => return Exit::BadInput(format!("cannot start the control loop: {e}")),
    };
    let state = AppState::new(
        &token,
        live.clone(),
        args.runs_dir.clone(),
        args.server.maps_dir.clone(),
        args.server.web_dir.clone(),
    )
    .with_calibration_dir(args.server.calibration_dir.clone());
    println!("console: http://{addr}/?token={token}");
    let _ = std::io::stdout().flush();
    eprintln!("comeback: the mission runs at {speed}x real time; Ctrl-C stops the server");
    let listener = listener.tap_io(|tcp| {
        let _ = tcp.set_nodelay(true);
    });
    let mut run = live.run.clone();
    let json = args.json;
    let runs_dir = args.runs_dir.clone();
    tokio::spawn(async move {
        // Report the end of the mission; the server goes on serving.
        while run.changed().await.is_ok() {
            let summary = run.borrow().summary.clone();
            if let Some(s) = summary {
                let _ = print_summary(&s, json, &runs_dir);
                let _ = std::io::stdout().flush();
                break;
            }
        }
    });
    let server = axum::serve(listener, app(state)).with_graceful_shutdown(async {
        let _ = tokio::signal::ctrl_c().await;
    });
    if let Err(e) = server.await {
        eprintln!("comeback: server error: {e}");
    }
    // Stop the mission and let it flush its log.
    let _ = live.command(MissionCommand::Abort);
    for _ in 0..50 {
        if handle.is_finished() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(40)).await;
    }
    let summary = live.run.borrow().summary.clone();
    match summary {
        Some(s) if s.outcome == "success" => Exit::Success,
        Some(_) => Exit::Failure,
        None => Exit::Failure,
    }
}
