//! `comeback run`: the mission on the rover's real devices, in real time,
//! with the ground station served beside it. A device whose driver cannot
//! open it is reported (`/api/config`) and self-configuration goes on
//! without it. The rover holds still until the console sends start, unless
//! `--start-now`.

use crate::serve_cmd::{serve_blocking, ServeOptions, Served, ServerArgs};
use crate::Exit;
use backend::data_dir::DataDirArgs;
use backend::shipped;
use clap::Args;
use rover::controller::config::RoverConfig;
use rover::geo::LatLon;
use rover::mission::HardwareMission;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct RunArgs {
    /// The rover configuration (TOML, configs/*_hardware.toml): each
    /// device's driver, port and line settings, the behaviours' weights. A
    /// relative path not found from here is looked up beside the binary.
    #[arg(long, value_name = "FILE")]
    pub config: PathBuf,
    /// The no-go map to plan on (JSON, maps/README.md) [default: none, the
    /// rover plans on an open field].
    #[arg(long, value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// The flag the rover returns to, LAT,LON in degrees (WGS84).
    #[arg(long, allow_hyphen_values = true, value_name = "LAT,LON")]
    pub flag: String,
    /// The field's elevation above sea level, metres (for the beacon's
    /// height above ground).
    #[arg(
        long,
        default_value_t = 0.0,
        allow_hyphen_values = true,
        value_name = "M"
    )]
    pub ground_alt_m: f64,
    /// The bearing the rover faces at the start, as the team surveyed it:
    /// map degrees clockwise from north (a sighting compass corrected for
    /// declination, a line to a landmark on the map). The rover leaves
    /// only once its compass agrees within
    /// `pose_estimator.heading.start_tolerance_deg`, or after
    /// `start_hold_s` with the compass distrusted [default: not surveyed].
    #[arg(long, allow_hyphen_values = true, value_name = "DEG")]
    pub start_bearing: Option<f64>,
    /// The mission ends (aborted) after this many seconds.
    #[arg(long, default_value_t = 7200.0, value_name = "S")]
    pub time_limit_s: f64,
    #[command(flatten)]
    pub server: ServerArgs,
    #[command(flatten)]
    pub data: DataDirArgs,
    /// Print the summary as one JSON line on stdout when the mission ends.
    #[arg(long)]
    pub json: bool,
    /// Drive off at once instead of waiting for the console's start.
    #[arg(long)]
    pub start_now: bool,
    /// Most detailed level in the run log: error, warn, info, debug, trace.
    #[arg(long, default_value = "debug", value_name = "LEVEL")]
    pub log_level: tracing::Level,
}

pub fn run(args: RunArgs) -> Exit {
    let folders = args.data.folders();
    if let Err(e) = folders.prepare(shipped::maps_dir().as_deref()) {
        return Exit::BadInput(e.to_string());
    }
    let config = match RoverConfig::load(&shipped::resolve(&args.config)) {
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
    if let Some(b) = args.start_bearing.filter(|b| !(-360.0..=360.0).contains(b)) {
        return Exit::BadInput(format!("--start-bearing {b}: outside -360..360"));
    }
    let mission = HardwareMission {
        map: args.map.as_deref().map(shipped::resolve),
        flag,
        ground_alt_m: args.ground_alt_m,
        time_limit_s: args.time_limit_s,
        start_bearing_deg: args.start_bearing,
    };
    let serve = ServeOptions {
        server: args.server,
        runs_dir: folders.runs,
        maps_dir: folders.maps,
        calibration_dir: folders.calibration,
        imagery_dir: folders.data.imagery(),
        tls_dir: folders.data.tls(),
        json: args.json,
        speed: 1.0,
        seed: None,
        log_level: args.log_level,
        wait_for_start: !args.start_now,
    };
    serve_blocking(Served::Hardware(mission), config, serve)
}
