//! `comeback doctor --config CONFIG [--json]`: checks the rover computer
//! and every device the configuration names before a run (the checks are
//! in `backend::doctor`). Exit code 0 when everything the configuration
//! needs answered, 1 when something is missing or silent, 2 for a bad
//! command line or configuration.

use crate::Exit;
use backend::data_dir::DataDirArgs;
use backend::doctor::{devices, host, Check, Report};
use backend::shipped;
use clap::Args;
use rover::controller::config::RoverConfig;
use std::path::PathBuf;
use std::time::Duration;

#[derive(Debug, Args)]
pub struct DoctorArgs {
    /// The rover configuration whose devices are opened and listened to
    /// (TOML, configs/*_hardware.toml). Looked up beside the binary when
    /// not found from here.
    #[arg(long, value_name = "FILE")]
    pub config: PathBuf,
    /// Print one JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// How long each device is listened to, seconds (the devices are
    /// probed side by side).
    #[arg(long, default_value_t = 3.0, value_name = "S")]
    pub listen_s: f64,
    /// The address `comeback run` will serve the console on, HOST:PORT:
    /// checked that it can be bound and who can reach it.
    #[arg(
        long,
        env = "COMEBACK_BIND",
        default_value = "127.0.0.1:8080",
        value_name = "HOST:PORT"
    )]
    pub bind: String,
    #[command(flatten)]
    pub data: DataDirArgs,
}

pub fn run(args: DoctorArgs) -> Exit {
    if !(args.listen_s.is_finite() && (0.1..=60.0).contains(&args.listen_s)) {
        return Exit::BadInput(format!("--listen-s {}: must be 0.1..60", args.listen_s));
    }
    let path = shipped::resolve(&args.config);
    let config = match RoverConfig::load(&path) {
        Ok(c) => c,
        Err(e) => return Exit::BadInput(e.to_string()),
    };
    let folders = args.data.folders();
    let mut checks: Vec<Check> = vec![host::serial_ports_check(), host::video_devices_check()];
    checks.extend(devices::probe_all(
        &config,
        Duration::from_secs_f64(args.listen_s),
    ));
    checks.push(host::data_dir_check(&folders));
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    checks.push(host::clock_check(now));
    checks.push(host::disk_check(&folders.runs));
    checks.push(host::realtime_check());
    checks.push(host::bind_check(&args.bind));
    let report = Report {
        config: path.display().to_string(),
        checks,
    };
    if args.json {
        println!("{}", report.to_json());
    } else {
        print!("{}", report.table());
    }
    if report.ok() {
        Exit::Success
    } else {
        Exit::Failure
    }
}
