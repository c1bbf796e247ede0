//! Simulation speed: whole missions run as fast as the CPU allows, against
//! the real clock, with a ground station that takes every telemetry
//! snapshot. One JSON line per run: `mission, seed, mission_time_s,
//! wall_time_s, ratio` (mission time per wall second; goals: >= 1000 for the
//! long game, >= 300 for the complete mission with the camera rendering)
//! and `stages`: the mean and p99 cost of each stage of a tick in µs
//! (sense, behaviours, planner, vision, fusion, telemetry, log; see
//! `rover::tick_budget`), so a slowdown shows where it came from. Stage
//! timing is on for these runs only; it adds two clock reads per stage.
//!
//! `cargo run --release -p rover --example bench_mission`

use rover::controller::config::RoverConfig;
use rover::controller::telemetry::Telemetry;
use rover::mission::{run_sim_with, MissionHooks, RunOptions};
use rover::sim::Scenario;
use rover::tick_budget;
use std::path::PathBuf;

/// A ground station that wants every snapshot and drops it: telemetry is
/// built each tick, as when the console is open.
struct Watching;

impl MissionHooks for Watching {
    fn wants_telemetry(&self) -> bool {
        true
    }
    fn publish(&mut self, telemetry: Telemetry) {
        std::hint::black_box(telemetry);
    }
}

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(path)
}

fn main() {
    let runs = std::env::temp_dir().join(format!("comeback-bench-mission-{}", std::process::id()));
    let cases = [
        (
            "long_game",
            "scenarios/white_lake.toml",
            "configs/gps_cmps_beacon.toml",
        ),
        (
            "complete",
            "scenarios/white_lake.toml",
            "configs/stage_beacon.toml",
        ),
        (
            "complete_hard",
            "scenarios/white_lake_hard.toml",
            "configs/stage_beacon.toml",
        ),
    ];
    for (name, scenario, config) in cases {
        let scenario = Scenario::load(&repo(scenario)).expect("scenario loads");
        let config = RoverConfig::load(&repo(config)).expect("config loads");
        for seed in 1..=3 {
            let opts = RunOptions {
                seed: Some(seed),
                runs_dir: runs.clone(),
                ..RunOptions::default()
            };
            tick_budget::enable();
            let s = run_sim_with(&scenario, &config, &opts, &mut Watching).expect("runs");
            let (ticks, costs) = tick_budget::take_report();
            let stages: serde_json::Map<String, serde_json::Value> = costs
                .iter()
                .map(|c| {
                    (
                        c.stage.name().to_string(),
                        serde_json::json!({
                            "mean_us": (c.mean_us * 100.0).round() / 100.0,
                            "p99_us": (c.p99_us * 100.0).round() / 100.0,
                        }),
                    )
                })
                .collect();
            println!(
                "{}",
                serde_json::json!({
                    "mission": name,
                    "seed": seed,
                    "outcome": s.outcome,
                    "mission_time_s": s.mission_time_s,
                    "wall_time_s": (s.wall_time_s * 1e4).round() / 1e4,
                    "ratio": (s.mission_time_s / s.wall_time_s).round(),
                    "ticks": ticks,
                    "stages": stages,
                })
            );
        }
    }
    let _ = std::fs::remove_dir_all(&runs);
}
