//! `comeback`: the rover controller, its simulator front-end and its
//! ground-station server (served by `run`, by `sim` without `--headless`
//! and when no command is given). Glue over the `rover` and `backend`
//! libraries: parse the command line, run, print. Anything a script reads
//! goes to stdout, one JSON object per line; messages for humans go to
//! stderr.
//!
//! Exit codes: 0 success, 1 mission failure (or no path, or `doctor`
//! found something missing), 2 bad input.

mod campaign_cmd;
mod doctor_cmd;
mod export_cmd;
mod gps_decode_cmd;
mod map_cmd;
mod plan_cmd;
mod replay_cmd;
mod run_cmd;
mod run_summary;
mod serve_cmd;
mod sim_cmd;
mod steady_malloc;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// `comeback --version`: the crate's version and the commit it was built
/// from (build.rs; "unknown" without git).
const VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (commit ",
    env!("COMEBACK_GIT_COMMIT"),
    ")"
);

const EXIT_CODES: &str = "\
Without a command: the default simulated mission (`sim --speed 10`) with its console.

Exit codes:
  0  success (the mission succeeded; the command did what it was asked)
  1  mission failure (any other outcome), no path (`plan`), or something the
     configuration needs is missing or silent (`doctor`)
  2  bad input: a message naming the file, field or flag on stderr, nothing on stdout";

#[derive(Debug, Parser)]
#[command(
    name = "comeback",
    version = VERSION,
    about = "Autonomous CanSat come-back rover: controller and simulator",
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a simulated mission.
    Sim(sim_cmd::SimArgs),
    /// Run the mission on the rover's real devices, serving the console.
    Run(run_cmd::RunArgs),
    /// Plan a path on a map file or a Moving AI benchmark grid.
    Plan(plan_cmd::PlanArgs),
    /// Build or check map files.
    Map(map_cmd::MapArgs),
    /// Decode a recorded NMEA capture into one JSON line per fix.
    GpsDecode(gps_decode_cmd::GpsDecodeArgs),
    /// Check the rover computer and every device a configuration names
    /// before a run.
    Doctor(doctor_cmd::DoctorArgs),
    /// Run many seeded simulated missions in parallel and report on them.
    Campaign(campaign_cmd::CampaignArgs),
    /// Feed a recorded run through a fresh controller and print the decisions that differ.
    Replay(replay_cmd::ReplayArgs),
    /// Make a GPX track, KML or telemetry CSV from a run's record.
    Export(export_cmd::ExportArgs),
}

/// Outcome of a subcommand, mapped to the exit code.
#[derive(Debug)]
pub enum Exit {
    Success,
    Failure,
    BadInput(String),
}

/// Log records from outside the control loop (the server's accept loop and
/// connections, device threads) go to stderr, `warn` and up unless
/// `COMEBACK_LOG` says otherwise (an `EnvFilter`, e.g. `server=debug`).
/// The control loop's own records go to its run log, which it installs on
/// its thread.
fn init_stderr_log() {
    let filter = tracing_subscriber::EnvFilter::try_from_env("COMEBACK_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    let _ = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(filter)
        .try_init();
}

fn main() -> ExitCode {
    steady_malloc::restart_with_fixed_mmap_threshold();
    init_stderr_log();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let exit = match cli.command {
        Some(Command::Sim(args)) => sim_cmd::run(args),
        Some(Command::Run(args)) => run_cmd::run(args),
        Some(Command::Plan(args)) => plan_cmd::run(args),
        Some(Command::Map(args)) => map_cmd::run(args),
        Some(Command::GpsDecode(args)) => gps_decode_cmd::run(args),
        Some(Command::Doctor(args)) => doctor_cmd::run(args),
        Some(Command::Campaign(args)) => campaign_cmd::run(args),
        Some(Command::Replay(args)) => replay_cmd::run(args),
        Some(Command::Export(args)) => export_cmd::run(args),
        None => sim_cmd::run_default(),
    };
    match exit {
        Exit::Success => ExitCode::SUCCESS,
        Exit::Failure => ExitCode::from(1),
        Exit::BadInput(msg) => {
            eprintln!("comeback: {msg}");
            ExitCode::from(2)
        }
    }
}
