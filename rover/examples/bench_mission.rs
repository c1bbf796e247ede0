//! Simulation speed: whole missions run headless, as fast as the CPU
//! allows, against the real clock. One JSON line per run:
//! `mission, seed, mission_time_s, wall_time_s, ratio` (mission time per
//! wall second; goals: >= 1000 for the long game, >= 300 for the complete
//! mission with the camera rendering).
//!
//! `cargo run --release -p rover --example bench_mission`

use rover::controller::config::RoverConfig;
use rover::mission::{run_sim, SimOptions};
use rover::sim::Scenario;
use std::path::PathBuf;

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
            let opts = SimOptions {
                seed: Some(seed),
                runs_dir: runs.clone(),
                ..SimOptions::default()
            };
            let s = run_sim(&scenario, &config, &opts).expect("runs");
            println!(
                "{}",
                serde_json::json!({
                    "mission": name,
                    "seed": seed,
                    "outcome": s.outcome,
                    "mission_time_s": s.mission_time_s,
                    "wall_time_s": (s.wall_time_s * 1e4).round() / 1e4,
                    "ratio": (s.mission_time_s / s.wall_time_s).round(),
                })
            );
        }
    }
    let _ = std::fs::remove_dir_all(&runs);
}
