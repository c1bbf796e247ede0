//! What the run record costs: the same simulated missions (same seeds, so
//! the same ticks) run headless without the record, with it but no frames,
//! and with frames at the default rate. One JSON line per case:
//! `record_us_per_tick` (extra wall time per tick over the unrecorded run,
//! the peer measured in the same process), `bytes_per_sim_minute` (run.mcap
//! size per simulated minute), `ratio_to_unrecorded` (wall time), and
//! `mb_per_30_min` (the goal: < 200 with frames).
//!
//! `cargo run --release -p rover --example bench_record`

use rover::controller::config::RoverConfig;
use rover::mission::{run_sim, RunOptions, Summary};
use rover::record::RecordOptions;
use rover::sim::Scenario;
use std::path::{Path, PathBuf};

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(path)
}

fn once(
    scenario: &Scenario,
    config: &RoverConfig,
    seed: u64,
    record: RecordOptions,
    runs: &Path,
) -> (Summary, u64) {
    let opts = RunOptions {
        seed: Some(seed),
        runs_dir: runs.to_path_buf(),
        record,
        ..RunOptions::default()
    };
    let s = run_sim(scenario, config, &opts).expect("runs");
    let bytes = std::fs::metadata(runs.join(&s.run_id).join("run.mcap")).map_or(0, |m| m.len());
    (s, bytes)
}

fn main() {
    let runs = std::env::temp_dir().join(format!("comeback-bench-record-{}", std::process::id()));
    let cases = [
        (
            "complete_with_camera",
            "scenarios/short_hil.toml",
            "configs/all.toml",
        ),
        (
            "long_game",
            "scenarios/white_lake.toml",
            "configs/gps_cmps_beacon.toml",
        ),
    ];
    for (name, scenario, config) in cases {
        let scenario = Scenario::load(&repo(scenario)).expect("scenario loads");
        let config = RoverConfig::load(&repo(config)).expect("config loads");
        let off = RecordOptions {
            enabled: false,
            ..RecordOptions::default()
        };
        let no_frames = RecordOptions {
            frame_rate_hz: 0.0,
            ..RecordOptions::default()
        };
        let frames = RecordOptions::default();
        // Warm-up (caches, the page cache of the config and map files).
        once(&scenario, &config, 1, off.clone(), &runs);
        for (variant, options) in [("no_frames", no_frames), ("frames", frames)] {
            let (mut base_wall, mut rec_wall, mut ticks, mut bytes, mut minutes) =
                (0.0, 0.0, 0u64, 0u64, 0.0);
            for seed in 1..=3 {
                let (b, _) = once(&scenario, &config, seed, off.clone(), &runs);
                let (r, size) = once(&scenario, &config, seed, options.clone(), &runs);
                assert_eq!(b.ticks, r.ticks, "seed {seed}: recording changed the run");
                base_wall += b.wall_time_s;
                rec_wall += r.wall_time_s;
                ticks += r.ticks;
                bytes += size;
                minutes += r.mission_time_s / 60.0;
            }
            let per_minute = bytes as f64 / minutes;
            println!(
                "{}",
                serde_json::json!({
                    "bench": "record",
                    "mission": name,
                    "variant": variant,
                    "ticks": ticks,
                    "record_us_per_tick": ((rec_wall - base_wall) / ticks as f64 * 1e6 * 10.0).round() / 10.0,
                    "unrecorded_us_per_tick": (base_wall / ticks as f64 * 1e6 * 10.0).round() / 10.0,
                    "ratio_to_unrecorded": ((rec_wall / base_wall) * 1000.0).round() / 1000.0,
                    "bytes_per_sim_minute": per_minute.round(),
                    "mb_per_30_min": (per_minute * 30.0 / 1e6 * 10.0).round() / 10.0,
                })
            );
        }
    }
    let _ = std::fs::remove_dir_all(&runs);
}
