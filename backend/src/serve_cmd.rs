//! Serving a mission: `comeback sim` without `--headless` (paced to
//! `--speed` times real time) and `comeback run` (the real rover, in real
//! time). The mission runs on its control-loop thread and the ground
//! station is served beside it. Prints `console: http://HOST:PORT/?token=TOKEN`
//! once listening; keeps serving after the mission ends, until Ctrl-C.

use crate::run_summary::print_summary;
use crate::Exit;
use backend::live;
use backend::{app, AppState};
use rover::controller::config::RoverConfig;
use rover::mission::{HardwareMission, MissionCommand, RunOptions};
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
    /// The address the console is served on, HOST:PORT; 0.0.0.0:8080 serves
    /// it to the rover's Wi-Fi, port 0 picks a free one.
    #[arg(
        long,
        env = "COMEBACK_BIND",
        default_value = "127.0.0.1:8080",
        value_name = "HOST:PORT"
    )]
    pub bind: String,
    /// The console's access token, at least 8 printable characters
    /// [default: a random one, printed in the console's link].
    #[arg(
        long,
        env = "COMEBACK_TOKEN",
        hide_env_values = true,
        value_name = "TOKEN"
    )]
    pub token: Option<String>,
    /// The viewer's token: telemetry, logs, frames, runs and the E-STOP,
    /// nothing else [default: COMEBACK_VIEWER_TOKEN, else no viewer token].
    #[arg(
        long,
        env = "COMEBACK_VIEWER_TOKEN",
        hide_env_values = true,
        value_name = "TOKEN"
    )]
    pub viewer_token: Option<String>,
    /// Read the tokens from this file instead (lines `operator: TOKEN` and
    /// `viewer: TOKEN`; `#` starts a comment), so they stay out of `ps`.
    #[arg(long, value_name = "FILE")]
    pub token_file: Option<PathBuf>,
    /// A DNS name the console may be opened by, besides IP addresses and
    /// localhost (repeatable).
    #[arg(long = "allow-host", value_name = "NAME")]
    pub allow_host: Vec<String>,
    /// Serve the console from this folder instead of the copy built in
    /// (while editing web/).
    #[arg(long, value_name = "DIR")]
    pub web_dir: Option<PathBuf>,
    /// Serve the console over TLS with this certificate chain (PEM), with
    /// --tls-key.
    #[arg(
        long,
        value_name = "FILE",
        requires = "tls_key",
        conflicts_with = "tls_self_signed"
    )]
    pub tls_cert: Option<PathBuf>,
    /// The private key (PEM) of --tls-cert.
    #[arg(long, value_name = "FILE", requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
    /// Serve the console over TLS with this rover's own certificate, made
    /// on first use and kept in <data-dir>/tls/ (the browser asks once to
    /// trust it: compare the fingerprint printed at start).
    #[arg(long)]
    pub tls_self_signed: bool,
    /// Also serve the mission live on the Foxglove WebSocket protocol here,
    /// HOST:PORT (port 0 picks a free one): every channel of the run record
    /// (controller input and output, telemetry, positions, the run log,
    /// camera frames at --record-fps), read-only. Loopback only unless
    /// --foxglove-allow-remote.
    #[arg(long, value_name = "HOST:PORT")]
    pub foxglove_bind: Option<String>,
    /// Let --foxglove-bind take a non-loopback address: the protocol has no
    /// token, so anyone on the network who reaches it sees the telemetry.
    #[arg(long, requires = "foxglove_bind")]
    pub foxglove_allow_remote: bool,
    /// Camera frames kept in the run record (run.mcap) per mission second,
    /// 0 to 30 (0: none); also the most served live on --foxglove-bind.
    #[arg(long, default_value_t = 2.0, value_name = "FPS")]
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
    pub maps_dir: PathBuf,
    pub calibration_dir: PathBuf,
    /// Uploaded imagery (`<data-dir>/imagery`).
    pub imagery_dir: PathBuf,
    /// The self-signed certificate's home (`<data-dir>/tls`).
    pub tls_dir: PathBuf,
    pub json: bool,
    pub speed: f64,
    pub seed: Option<u64>,
    pub log_level: tracing::Level,
    pub wait_for_start: bool,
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

/// A token the cookie and a header can carry.
fn check_token(flag: &str, token: &str) -> Result<(), String> {
    if !token
        .bytes()
        .all(|b| b.is_ascii_graphic() && b != b';' && b != b',')
        || token.len() < 8
    {
        return Err(format!(
            "{flag}: use at least 8 printable characters, without ';' or ','"
        ));
    }
    Ok(())
}

/// The operator's token and the viewer's (if any): from `--token-file`,
/// else the flags and their variables; the operator's is random unless
/// given.
pub fn tokens(args: &ServerArgs) -> Result<(String, Option<String>), String> {
    let (mut operator, mut viewer) = (args.token.clone(), args.viewer_token.clone());
    if let Some(path) = &args.token_file {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("--token-file {}: {e}", path.display()))?;
        for (i, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let at = format!("--token-file {} line {}", path.display(), i + 1);
            match line.split_once(':').map(|(k, v)| (k.trim(), v.trim())) {
                Some(("operator", v)) => operator = Some(v.to_string()),
                Some(("viewer", v)) => viewer = Some(v.to_string()),
                _ => {
                    return Err(format!(
                        "{at}: expected `operator: TOKEN` or `viewer: TOKEN`"
                    ))
                }
            }
        }
    }
    let operator = operator.unwrap_or_else(backend::api::auth::new_token);
    check_token("--token", &operator)?;
    if let Some(v) = &viewer {
        check_token("--viewer-token", v)?;
        if v == &operator {
            return Err("--viewer-token: must differ from the operator's token".into());
        }
    }
    Ok((operator, viewer))
}

/// The server's TLS, when asked for: the team's certificate or the rover's
/// own. The names a self-signed certificate is made for: the bound
/// address, the allowed host names.
fn server_tls(
    args: &ServeOptions,
    bound: std::net::SocketAddr,
) -> Result<Option<backend::tls::Tls>, String> {
    let s = &args.server;
    match (&s.tls_cert, &s.tls_key, s.tls_self_signed) {
        (Some(cert), Some(key), false) => backend::tls::load(cert, key).map(Some),
        (None, None, true) => {
            let mut names = s.allow_host.clone();
            if !bound.ip().is_unspecified() {
                names.push(bound.ip().to_string());
            }
            backend::tls::self_signed(&args.tls_dir, &names).map(Some)
        }
        (None, None, false) => Ok(None),
        _ => Err("TLS: give --tls-cert with --tls-key, or --tls-self-signed".into()),
    }
}

async fn serve(served: Served, config: RoverConfig, args: ServeOptions) -> Exit {
    match backend::listen::raise_nofile_limit() {
        Ok(n) => tracing::debug!(target: "server", limit = n, "open-file limit"),
        Err(e) => eprintln!("comeback: could not raise the open-file limit: {e}"),
    }
    // Checked before anything listens: a remote Foxglove bind is refused.
    let foxglove_addr = match &args.server.foxglove_bind {
        Some(bind) => {
            match backend::foxglove_live::check_bind(bind, args.server.foxglove_allow_remote) {
                Ok(a) => Some(a),
                Err(e) => return Exit::BadInput(e),
            }
        }
        None => None,
    };
    let listener = match backend::listen::bind(&args.server.bind).await {
        Ok(l) => l,
        Err(e) => return Exit::BadInput(format!("--bind {}: {e}", args.server.bind)),
    };
    let addr = match listener.local_addr() {
        Ok(a) => a,
        Err(e) => return Exit::BadInput(format!("--bind {}: {e}", args.server.bind)),
    };
    let tls = match server_tls(&args, addr) {
        Ok(t) => t,
        Err(e) => return Exit::BadInput(e),
    };
    let (token, viewer_token) = match tokens(&args.server) {
        Ok(v) => v,
        Err(e) => return Exit::BadInput(e),
    };
    let speed = args.speed;
    let record = match args.server.record_options() {
        Ok(r) => r,
        Err(e) => return Exit::BadInput(e),
    };
    let frame_rate_hz = record.frame_rate_hz;
    let opts = RunOptions {
        seed: args.seed,
        runs_dir: args.runs_dir.clone(),
        log_level: args.log_level,
        pace: Some(speed),
        wait_for_start: args.wait_for_start,
        stepper: None,
        record,
    };
    let foxglove = match foxglove_addr {
        Some(a) => match backend::foxglove_live::FoxgloveServer::start(a).await {
            Ok(f) => Some(f),
            Err(e) => return Exit::BadInput(e),
        },
        None => None,
    };
    if let Served::Sim(scenario) = &served {
        // The simulator's picture of its world, for the console's imagery:
        // drawn on its own thread, the server does not wait for it.
        let scenario = (**scenario).clone();
        let dir = args.runs_dir.join("imagery");
        std::thread::spawn(move || write_sim_imagery(&scenario, &dir));
    }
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
        args.maps_dir.clone(),
        args.server.web_dir.clone(),
    )
    .with_calibration_dir(args.calibration_dir.clone())
    .with_imagery_dir(args.imagery_dir.clone())
    .with_viewer_token(viewer_token.as_deref())
    .with_allowed_hosts(args.server.allow_host.clone())
    .with_tls(tls.is_some());
    // Fed from the console's own channels and camera feed, on tasks of its
    // own; frames at most as often as the record keeps them.
    let _foxglove_task = foxglove
        .as_ref()
        .map(|f| f.publish(&live, &state.camera, frame_rate_hz));
    let scheme = if tls.is_some() { "https" } else { "http" };
    println!("console: {scheme}://{addr}/?token={token}");
    if let Some(v) = &viewer_token {
        println!("viewer console: {scheme}://{addr}/?token={v}");
    }
    if let Some(t) = &tls {
        eprintln!(
            "comeback: TLS certificate {} (SHA-256 {})",
            t.cert_path.display(),
            t.fingerprint
        );
    }
    let _ = std::io::stdout().flush();
    if let Some(f) = &foxglove {
        eprintln!(
            "foxglove: {} (open in Foxglove: Open connection → Foxglove WebSocket)",
            f.url()
        );
        if !f.addr().ip().to_canonical().is_loopback() {
            eprintln!("comeback: the Foxglove server is open to the network: anyone who reaches it sees the telemetry and the run log (read-only; the protocol has no token)");
        }
    }
    eprintln!("comeback: the mission runs at {speed}x real time; Ctrl-C stops the server");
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
    let stop = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    let limits = backend::listen::Limits::default();
    match tls {
        Some(t) => backend::listen::serve_tls(listener, app(state), limits, t.acceptor, stop).await,
        None => backend::listen::serve(listener, app(state), limits, stop).await,
    }
    if let Some(f) = foxglove {
        f.stop();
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
        Some(s) if s.outcome == rover::controller::outcome::Outcome::Success => Exit::Success,
        Some(_) => Exit::Failure,
        None => Exit::Failure,
    }
}

/// Writes `<dir>/<scenario>_sim.tif`; a scenario without a map has nothing
/// to draw it over.
fn write_sim_imagery(scenario: &Scenario, dir: &std::path::Path) {
    match rover::mission::load_scenario_map(scenario) {
        Ok(Some(map)) => match backend::imagery::write_sim_picture(scenario, &map, dir) {
            Ok(path) => {
                tracing::info!(target: "sim", file = %path.display(), "top-down picture of the world written")
            }
            Err(e) => eprintln!("comeback: the simulator's picture: {e}"),
        },
        Ok(None) => {}
        Err(e) => eprintln!("comeback: the simulator's picture: {e}"),
    }
}
