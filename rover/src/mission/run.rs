//! A whole run: its run directory, run log and record, the set-up, the
//! loop, and the summary (`run_sim` for the simulated world,
//! `run_hardware_with` for a real rover).

use super::run_loop::run_loop;
use super::*;
use crate::controller::config::RoverConfig;
use crate::event::Event;
use crate::record::sink::McapSink;
use crate::record::tick::TickRecorder;
use crate::record::MissionRecord;
use crate::runlog::{new_run_dir, MissionClock, RunLogLayer};
use crate::sim::Scenario;
use tracing_subscriber::layer::SubscriberExt;

/// Runs a simulated mission to its end, writing `runs/<run_id>/log.jsonl`.
pub fn run_sim(
    scenario: &Scenario,
    config: &RoverConfig,
    opts: &RunOptions,
) -> Result<Summary, MissionError> {
    run_sim_with(scenario, config, opts, &mut Headless)
}

/// Like `run_sim`, reporting to and taking commands from `hooks`.
pub fn run_sim_with(
    scenario: &Scenario,
    config: &RoverConfig,
    opts: &RunOptions,
    hooks: &mut dyn MissionHooks,
) -> Result<Summary, MissionError> {
    let seed = opts.seed.unwrap_or(scenario.seed);
    run_mission_with(&scenario.name, seed, config, opts, hooks, || {
        setup_sim(scenario, config, seed)
    })
}

/// Runs a mission on the rover's real devices, in real time.
pub fn run_hardware_with(
    mission: &HardwareMission,
    config: &RoverConfig,
    opts: &RunOptions,
    hooks: &mut dyn MissionHooks,
) -> Result<Summary, MissionError> {
    let opts = RunOptions {
        pace: Some(1.0),
        ..opts.clone()
    };
    run_mission_with(&config.name, 0, config, &opts, hooks, || {
        setup_hardware(mission, config)
    })
}

/// The run directory and log around one mission's loop.
pub(super) fn run_mission_with(
    label: &str,
    seed: u64,
    config: &RoverConfig,
    opts: &RunOptions,
    hooks: &mut dyn MissionHooks,
    setup: impl FnOnce() -> Result<MissionSetup, MissionError>,
) -> Result<Summary, MissionError> {
    let (run_id, dir) =
        new_run_dir(&opts.runs_dir, label, seed).map_err(|source| MissionError::RunDir {
            path: opts.runs_dir.display().to_string(),
            source,
        })?;
    let clock = MissionClock::default();
    let log_path = dir.join("log.jsonl");
    let start_unix_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    let mcap_path = dir.join("run.mcap");
    let sink = match opts.record.enabled {
        true => Some(
            McapSink::create(&mcap_path, start_unix_ns, opts.record.clone()).map_err(|source| {
                MissionError::RunDir {
                    path: mcap_path.display().to_string(),
                    source,
                }
            })?,
        ),
        false => None,
    };
    let recording = sink.is_some();
    let sink = sink.map(|s| Box::new(s) as Box<dyn crate::runlog::SideFile>);
    let mut layer = RunLogLayer::create_with_record(&log_path, sink, clock.clone(), opts.log_level)
        .map_err(|source| MissionError::RunDir {
            path: log_path.display().to_string(),
            source,
        })?;
    let mut recorder = TickRecorder::new(
        recording.then(|| layer.recorder()),
        opts.record.frame_rate_hz,
    );
    if let Some(tap) = hooks.log_tap() {
        layer = layer.with_tap(tap);
    }
    hooks.run_started(&run_id, &log_path);
    hooks.time_zero(start_unix_ns);
    let subscriber = tracing_subscriber::registry().with(layer.clone());
    let result = tracing::subscriber::with_default(subscriber, || {
        tracing::info!(target: "mission", event = Event::RunStarted.name(), run_id = %run_id, seed, label, config = %config.name, "run starts");
        let setup = setup()?;
        recorder.start(
            MissionRecord {
                run_id: run_id.clone(),
                label: label.to_string(),
                seed,
                config_name: config.name.clone(),
                kind: if setup.world.is_some() {
                    "sim"
                } else {
                    "hardware"
                }
                .into(),
                zone: setup.zone,
                flag: setup.controller.flag(),
                ground_alt_m: setup.ground_alt_m,
                map_name: setup.map_name.clone(),
                devices: setup.robot.present(),
                tick_hz: config.controller.tick_hz,
                time_limit_s: Some(setup.time_limit_s),
                start_bearing_deg: setup.start_bearing_deg,
                start_unix_ns,
            },
            config,
            setup.map.as_deref(),
        );
        Ok(run_loop(
            setup,
            config,
            opts,
            &clock,
            run_id.clone(),
            hooks,
            &mut recorder,
        ))
    });
    if let Ok(summary) = &result {
        recorder.summary(serde_json::to_value(summary).unwrap_or_default());
    }
    if let Some(e) = layer.close_record() {
        tracing::error!(target: "mission", error = %e, path = %mcap_path.display(), "the run record is incomplete");
    }
    layer.flush();
    if let Some(stepper) = &opts.stepper {
        stepper.finish(result.as_ref().ok().map(|s| s.ticks));
    }
    if let Ok(summary) = &result {
        if let Ok(text) = serde_json::to_string_pretty(summary) {
            let _ = crate::atomic_write::write_atomic(
                &dir.join("summary.json"),
                (text + "\n").as_bytes(),
            );
        }
        hooks.finished(summary);
    }
    result
}
