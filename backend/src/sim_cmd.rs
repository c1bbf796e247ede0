//! `comeback sim`: load a scenario and a rover configuration, run the
//! mission in the simulated world, print the summary.

use crate::run_summary::print_summary;
use crate::serve_cmd::{serve_blocking, ServeOptions, Served, ServerArgs};
use crate::Exit;
use backend::data_dir::DataDirArgs;
use backend::shipped;
use clap::Args;
use rover::controller::config::{RoverConfig, TaskRequest};
use rover::mission::{self, MissionError, RunOptions};
use rover::sim::Scenario;
use std::path::PathBuf;

/// The default demo shows the whole mission: every page works (the camera
/// and the arm are there for the calibration page), and the CanSat is
/// released low so the rover moves within seconds.
pub const DEFAULT_SCENARIO: &str = "scenarios/white_lake_demo.toml";
pub const DEFAULT_CONFIG: &str = "configs/all.toml";
/// The default demo runs this many times faster than real time so that a
/// 20-minute mission is watchable in about two.
pub const DEFAULT_DEMO_SPEED: f64 = 10.0;

#[derive(Debug, Args)]
pub struct SimArgs {
    /// Run to the end as fast as the CPU allows, without the console.
    #[arg(long)]
    pub headless: bool,
    /// The simulated world (TOML, scenarios/README.md): start, CanSat drop,
    /// wind, flag, faults, seed. A relative path not found from here is
    /// looked up beside the binary.
    #[arg(long, default_value = DEFAULT_SCENARIO, value_name = "FILE")]
    pub scenario: PathBuf,
    /// The rover configuration (TOML, configs/): devices, behaviours and
    /// their weights. Looked up like --scenario.
    #[arg(long, default_value = DEFAULT_CONFIG, value_name = "FILE")]
    pub config: PathBuf,
    /// Overrides the scenario's seed (the same seed gives the same run).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Print the summary as one JSON line on stdout.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub data: DataDirArgs,
    /// Times faster than real time, without --headless [default: 1].
    #[arg(long, value_name = "FACTOR")]
    pub speed: Option<f64>,
    /// The console (without --headless).
    #[command(flatten)]
    pub server: ServerArgs,
    /// Hold the rover until the console sends start.
    #[arg(long)]
    pub wait_for_start: bool,
    /// Narrow the abstract behaviours to these, comma-separated: "3" (home),
    /// "1,3" (long game), "2" (short game) [default: the configuration's].
    #[arg(long, value_name = "LIST")]
    pub tasks: Option<String>,
    /// Most detailed level in the run log: error, warn, info, debug, trace.
    #[arg(long, default_value = "debug", value_name = "LEVEL")]
    pub log_level: tracing::Level,
}

/// `cargo run --release` with no arguments: the default mission, paced.
pub fn run_default() -> Exit {
    eprintln!("comeback: no command given: running the default simulated mission ({DEFAULT_SCENARIO}, {DEFAULT_CONFIG}) at {DEFAULT_DEMO_SPEED}x real time; `comeback --help` lists commands");
    /// `comeback sim --speed 10`, with every other option at its default.
    #[derive(clap::Parser)]
    struct Default {
        #[command(flatten)]
        sim: SimArgs,
    }
    let speed = DEFAULT_DEMO_SPEED.to_string();
    match <Default as clap::Parser>::try_parse_from(["comeback", "--speed", speed.as_str()]) {
        Ok(d) => run(d.sim),
        Err(e) => Exit::BadInput(e.to_string()),
    }
}

pub fn run(args: SimArgs) -> Exit {
    if let Some(speed) = args.speed {
        if !(speed.is_finite() && speed > 0.0) {
            return Exit::BadInput(format!("--speed {speed}: must be a positive number"));
        }
    }
    let folders = args.data.folders();
    let prepared = if args.headless {
        folders.prepare_runs()
    } else {
        folders.prepare(shipped::maps_dir().as_deref())
    };
    if let Err(e) = prepared {
        return Exit::BadInput(e.to_string());
    }
    let scenario_path = shipped::resolve(&args.scenario);
    let config_path = shipped::resolve(&args.config);
    let (scenario, mut config) = match mission::load_inputs(&scenario_path, &config_path) {
        Ok(v) => v,
        Err(e) => return Exit::BadInput(e.to_string()),
    };
    if let Some(tasks) = &args.tasks {
        match TaskRequest::parse_behaviors(tasks) {
            Ok(list) => config.tasks.behaviors = Some(list),
            Err(e) => return Exit::BadInput(e),
        }
    }
    if !args.headless {
        return serve_sim(scenario, config, args);
    }
    if args.server.foxglove_bind.is_some() {
        return Exit::BadInput(
            "--foxglove-bind: serves a mission with its console, not with --headless".into(),
        );
    }
    let record = match args.server.record_options() {
        Ok(r) => r,
        Err(e) => return Exit::BadInput(e),
    };
    let opts = RunOptions {
        seed: args.seed,
        runs_dir: folders.runs,
        log_level: args.log_level,
        pace: None,
        wait_for_start: false,
        stepper: None,
        record,
    };
    let summary = match mission::run_sim(&scenario, &config, &opts) {
        Ok(s) => s,
        Err(MissionError::Input(msg)) => return Exit::BadInput(msg),
        Err(e) => return Exit::BadInput(e.to_string()),
    };
    print_summary(&summary, args.json, &opts.runs_dir)
}

/// The serving side of a simulated mission with the console.
fn serve_options(args: &SimArgs) -> ServeOptions {
    let folders = args.data.folders();
    ServeOptions {
        server: args.server.clone(),
        runs_dir: folders.runs,
        maps_dir: folders.maps,
        calibration_dir: folders.calibration,
        imagery_dir: folders.data.imagery(),
        tls_dir: folders.data.tls(),
        json: args.json,
        speed: args.speed.unwrap_or(1.0),
        seed: args.seed,
        log_level: args.log_level,
        wait_for_start: args.wait_for_start,
    }
}

fn serve_sim(scenario: Scenario, config: RoverConfig, args: SimArgs) -> Exit {
    serve_blocking(
        Served::Sim(Box::new(scenario)),
        config,
        serve_options(&args),
    )
}
