//! `comeback run`: the mission on the rover's real devices, in real time,
//! with the ground station served beside it. A device whose driver cannot
//! open it is reported (`/api/config`) and self-configuration goes on
//! without it. The rover holds still until the console sends start, unless
//! `--start-now`.

use crate::serve_cmd::{serve_blocking, ServeOptions, Served, ServerArgs};
use crate::Exit;
use clap::Args;
use rover::controller::config::RoverConfig;
use rover::geo::LatLon;
use rover::mission::HardwareMission;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct RunArgs {
    /// The rover configuration (devices, drivers, weights).
    #[arg(long)]
    pub config: PathBuf,
    /// The no-go map to plan on.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// The flag the rover returns to, LAT,LON.
    #[arg(long, allow_hyphen_values = true)]
    pub flag: String,
    /// The field's elevation above sea level, m (for the beacon's height above ground).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub ground_alt_m: f64,
    #[arg(long, default_value_t = 7200.0)]
    pub time_limit_s: f64,
    #[command(flatten)]
    pub server: ServerArgs,
    #[arg(long, default_value = "runs")]
    pub runs_dir: PathBuf,
    /// Print the summary as one JSON line when the mission ends.
    #[arg(long)]
    pub json: bool,
    /// Drive off at once instead of waiting for the console's start.
    #[arg(long)]
    pub start_now: bool,
    #[arg(long, default_value = "debug")]
    pub log_level: tracing::Level,
}

pub fn run(args: RunArgs) -> Exit {
    let config = match RoverConfig::load(&args.config) {
        Ok(c) => c,
        Err(e) => return Exit::BadInput(e.to_string()),
    };
    let flag = match LatLon::parse(&args.flag) {
        Ok(f) => f,
        Err(e) => return Exit::BadInput(format!("--flag: {e}")),
    };
    if !(args.time_limit_s.is_finite() && args.time_limit_s > 0.0) {
        return Exit::BadInput(format!(
            "--time-limit-s {}: must be positive",
            args.time_limit_s
        ));
    }
    if !(-500.0..=9000.0).contains(&args.ground_alt_m) {
        return Exit::BadInput(format!(
            "--ground-alt-m {}: outside -500..9000",
            args.ground_alt_m
        ));
    }
    let mission = HardwareMission {
        map: args.map.clone(),
        flag,
        ground_alt_m: args.ground_alt_m,
        time_limit_s: args.time_limit_s,
    };
    let serve = ServeOptions {
        server: args.server,
        runs_dir: args.runs_dir,
        json: args.json,
        speed: 1.0,
        seed: None,
        log_level: args.log_level,
        wait_for_start: !args.start_now,
    };
    serve_blocking(Served::Hardware(mission), config, serve)
}
