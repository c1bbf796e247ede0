//! `comeback replay RUN --config CONFIG [--json]`: feeds a recorded run's
//! readings through a fresh controller built from CONFIG and prints the
//! decisions that differ: the first tick whose command differs beyond the
//! tolerance and both behaviour timelines side by side. RUN is a run
//! folder, its run.mcap, or a run id under --runs-dir.
//!
//! Exit codes: 0 the same decisions, 1 they differ, 2 bad input.

use crate::Exit;
use clap::Args;
use rover::controller::config::RoverConfig;
use rover::record::reader::RunRecord;
use rover::record::replay::{replay, BehaviorChange, ReplayReport};
use rover::record::topics;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The run: its folder, its run.mcap, or its id under --runs-dir.
    pub run: String,
    /// The rover configuration to replay with (the recorded one reproduces the run).
    #[arg(long)]
    pub config: PathBuf,
    #[arg(long, default_value = "runs")]
    pub runs_dir: PathBuf,
    /// Largest |Δspeed| or |Δturn| that still counts as the same command.
    #[arg(long, default_value_t = 1e-9)]
    pub tolerance: f64,
    /// Print the report as one JSON line.
    #[arg(long)]
    pub json: bool,
}

/// Where the record of `run` is.
pub fn record_path(run: &str, runs_dir: &std::path::Path) -> PathBuf {
    let p = PathBuf::from(run);
    if p.is_file() {
        return p;
    }
    if p.is_dir() {
        return p.join("run.mcap");
    }
    runs_dir.join(run).join("run.mcap")
}

pub fn run(args: ReplayArgs) -> Exit {
    if !(args.tolerance.is_finite() && args.tolerance >= 0.0) {
        return Exit::BadInput(format!("--tolerance {}: must be >= 0", args.tolerance));
    }
    let config = match RoverConfig::load(&args.config) {
        Ok(c) => c,
        Err(e) => return Exit::BadInput(e.to_string()),
    };
    let path = record_path(&args.run, &args.runs_dir);
    let record = match RunRecord::open(&path, Some(&[topics::INPUT, topics::OUTPUT])) {
        Ok(r) => r,
        Err(e) => return Exit::BadInput(e.to_string()),
    };
    let report = match replay(
        &record,
        &config,
        &args.config.display().to_string(),
        args.tolerance,
    ) {
        Ok(r) => r,
        Err(e) => return Exit::BadInput(format!("{}: {e}", path.display())),
    };
    if args.json {
        match serde_json::to_string(&report) {
            Ok(line) => println!("{line}"),
            Err(e) => return Exit::BadInput(format!("report: {e}")),
        }
    } else {
        print_report(&report);
    }
    if report.identical() {
        Exit::Success
    } else {
        Exit::Failure
    }
}

fn behavior(b: Option<u8>) -> String {
    b.map_or("-".into(), |n| n.to_string())
}

fn print_report(r: &ReplayReport) {
    println!(
        "run {} replayed with {}: {} recorded ticks, {} replayed",
        r.run_id, r.config, r.recorded_ticks, r.replayed_ticks
    );
    if let Some(stopped) = &r.record_stopped {
        println!("the record stops early: {stopped}");
    }
    match &r.first_difference {
        None if r.identical() => println!(
            "the same decisions on every tick (tolerance {})",
            r.tolerance
        ),
        None => println!("the same decisions on every tick both have, but a different length"),
        Some(d) => {
            println!(
                "{} ticks differ; first at tick {} (t = {:.1} s): {}",
                r.differing_ticks,
                d.tick,
                d.t,
                d.what.join(", ")
            );
            println!(
                "  recorded: speed {:+.4} turn {:+.4} arm {:?} behaviour {}",
                d.recorded.drive.speed,
                d.recorded.drive.turn,
                d.recorded.arm,
                behavior(d.recorded.active_behavior)
            );
            println!(
                "  replayed: speed {:+.4} turn {:+.4} arm {:?} behaviour {}",
                d.replayed.drive.speed,
                d.replayed.drive.turn,
                d.replayed.arm,
                behavior(d.replayed.active_behavior)
            );
        }
    }
    println!(
        "end: recorded {}, replayed {}",
        r.recorded_end.as_deref().unwrap_or("(none)"),
        r.replayed_end.as_deref().unwrap_or("(none)")
    );
    println!(
        "{:<28} {:<28}",
        "recorded behaviours", "replayed behaviours"
    );
    let cell = |c: Option<&BehaviorChange>| {
        c.map_or(String::new(), |c| {
            format!("{:>8.1} s  behaviour {}", c.t, behavior(c.behavior))
        })
    };
    for i in 0..r.recorded_timeline.len().max(r.replayed_timeline.len()) {
        println!(
            "{:<28} {:<28}",
            cell(r.recorded_timeline.get(i)),
            cell(r.replayed_timeline.get(i))
        );
    }
}
