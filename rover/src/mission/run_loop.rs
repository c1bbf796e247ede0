//! The control loop: each tick drains the commands, steps the world (in
//! simulation), reads the devices, runs the controller, drives, and
//! publishes telemetry and camera frames; paced, stepped or as fast as the
//! CPU allows.

use super::summary::{estimated_end, sim_end};
use super::*;
use crate::controller::config::RoverConfig;
use crate::controller::outcome::{Outcome, Reason};
use crate::controller::telemetry::{LoopFacts, LoopState, SimTelemetry, Telemetry};
use crate::controller::EndReason;
use crate::devices::{Device, DeviceKind};
use crate::event::Event;
use crate::geo::{Point, UtmZone};
use crate::record::tick::TickRecorder;
use crate::runlog::MissionClock;
use crate::sim::SimWorld;
use crate::tick_budget::{self, Stage};
use crate::vision::{Calibration, CalibrationOutcome, SharedCameraBlobfinder};
use std::sync::Arc;
use std::time::{Duration, Instant};

pub(super) fn run_loop(
    mut s: MissionSetup,
    config: &RoverConfig,
    opts: &RunOptions,
    clock: &MissionClock,
    run_id: String,
    hooks: &mut dyn MissionHooks,
    recorder: &mut TickRecorder,
) -> Summary {
    hooks.configured(&ConfigReport {
        config_name: config.name.clone(),
        devices: s.robot.present(),
        problems: s.open_problems.clone(),
        tasks: s.controller.tasks().clone(),
    });
    if let Some(camera) = &s.camera {
        hooks.calibration(&camera.lock().calibration_state());
    }
    // Wall time of the last capture made for watchers only.
    let mut last_view_capture: Option<Instant> = None;
    let wall_start = Instant::now();
    let dt = 1.0 / config.controller.tick_hz;
    let mut ticks: u64 = 0;
    let mut overruns: u64 = 0;
    let mut last_tick_ms = 0.0;
    let mut worst_tick_ms: f64 = 0.0;
    let mut state = if opts.wait_for_start {
        LoopState::WaitingForStart
    } else {
        LoopState::Running
    };
    let mut aborted = false;
    // A stepped loop keeps no pace: its ticks wait for the test instead.
    let pace = opts.pace.filter(|_| opts.stepper.is_none());
    let watchdog = start_watchdog(&mut s);
    // The E-STOP as commanded: latched, it keeps Resume from applying.
    let mut estop = false;
    // log.jsonl gets the position once a mission second.
    let position_every = (config.controller.tick_hz.round() as u64).max(1);
    let reason = loop {
        if let Some(stepper) = &opts.stepper {
            stepper.await_tick(ticks);
        }
        let now = ticks as f64 * dt;
        clock.set(now);
        if let Some(pace) = pace {
            let due = Duration::from_secs_f64(now / pace);
            if let Some(wait) = due.checked_sub(wall_start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        let tick_start = Instant::now();
        for cmd in hooks.commands() {
            tracing::info!(target: "mission", command = cmd.name(), "command from the ground station");
            match cmd {
                MissionCommand::Start if state == LoopState::WaitingForStart => {
                    state = LoopState::Running
                }
                MissionCommand::Pause if state == LoopState::Running => state = LoopState::Paused,
                MissionCommand::Resume if state == LoopState::Paused && !estop => {
                    state = LoopState::Running
                }
                MissionCommand::Abort => aborted = true,
                MissionCommand::Estop => {
                    estop = true;
                    recorder.estop(true);
                    s.controller.set_estop(true)
                }
                MissionCommand::EstopClear => {
                    estop = false;
                    recorder.estop(false);
                    s.controller.set_estop(false);
                    // Clearing never restarts motion: Resume does.
                    if state == LoopState::Running {
                        state = LoopState::Paused;
                        tracing::warn!(target: "mission", "E-STOP cleared — Resume to drive");
                    }
                }
                MissionCommand::Note(note) => {
                    tracing::info!(target: "mission", note = %note, "operator note")
                }
                // The summary's no-go check stays on the map the run began
                // with: the path before the swap was planned on it.
                MissionCommand::SetMap(map, name) => {
                    recorder.map(ticks, now, &map, &name);
                    s.controller.set_map(map, name)
                }
                MissionCommand::SetCalibration {
                    id,
                    calibration,
                    profile,
                } => set_calibration(s.camera.as_ref(), hooks, id, &calibration, profile),
                other => {
                    tracing::info!(target: "mission", command = other.name(), "command does not apply now")
                }
            }
        }
        s.controller.set_hold(state != LoopState::Running);
        if aborted {
            s.controller.abort();
        }
        tick_budget::time(Stage::Sense, || {
            if let Some(world) = &s.world {
                world.step_to(now);
            }
        });
        let watching = hooks.wants_frames() && s.camera.is_some();
        let view_due = watching
            && last_view_capture.is_none_or(|t| t.elapsed().as_secs_f64() >= 1.0 / VIEW_FPS);
        s.robot.watch_blobfinder(view_due);
        if view_due {
            last_view_capture = Some(Instant::now());
        }
        let keep_frame = recorder.frame_due(now);
        if let Some(camera) = &s.camera {
            let mut camera = camera.lock();
            camera.set_watched(watching);
            camera.keep_frame(keep_frame);
        }
        let sensors = tick_budget::time(Stage::Sense, || s.robot.sense(now));
        if let Some(camera) = &s.camera {
            let mut camera = camera.lock();
            // Only frames the controller read go into the record.
            if let Some(frame) = camera.take_kept_frame() {
                if sensors.blobs.is_some() {
                    recorder.frame(now, frame);
                }
            }
            if let Some(view) = camera.take_view() {
                hooks.publish_frame(view);
            }
        }
        let health = s.robot.health(now);
        let hold = state != LoopState::Running;
        let report = tick_budget::time(Stage::Behaviours, || s.controller.tick(&sensors, &health));
        let out = &report.output;
        s.robot.command_drive(out.drive, now);
        if let Some(cmd) = out.arm {
            s.robot.command_arm(cmd, now);
        }
        s.robot.want_blobfinder(out.wants_camera);
        if let Some(dog) = &watchdog {
            dog.tick_done(now);
        }
        let tick = ticks;
        ticks += 1;
        let log_position_now = tick.is_multiple_of(position_every);
        let relay_ticks = hooks.wants_ticks();
        if hooks.wants_telemetry() || recorder.active() || log_position_now || relay_ticks {
            let _stage = tick_budget::enter(Stage::Telemetry);
            // What only the loop knows; the controller builds the snapshot.
            let facts = LoopFacts {
                loop_state: state,
                tick_overruns: overruns,
                last_tick_ms,
                worst_tick_ms,
                tick_period_ms: opts.pace.map(|pace| dt / pace * 1e3),
                time_limit_s: Some(s.time_limit_s),
                published_unix_ms: std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0.0, |d| d.as_secs_f64() * 1e3),
                sim: s.world.as_ref().map(|w| sim_telemetry(w, s.zone)),
                vision: s.camera.as_ref().map(|c| c.lock().telemetry(now)),
            };
            let t = s.controller.telemetry(&report, health.clone(), facts);
            if log_position_now {
                log_position(&t, &sensors);
            }
            if hooks.wants_telemetry() {
                hooks.publish(t.clone());
            }
            let relayed =
                recorder.tick(tick, &sensors, &health, hold, aborted, out, t, relay_ticks);
            if let Some(r) = relayed {
                hooks.publish_tick(Arc::new(r));
            }
        }
        tick_budget::end_tick();
        last_tick_ms = tick_start.elapsed().as_secs_f64() * 1e3;
        worst_tick_ms = worst_tick_ms.max(last_tick_ms);
        if let Some(pace) = pace {
            if tick_start.elapsed().as_secs_f64() > dt / pace {
                overruns += 1;
                tracing::warn!(target: "mission", overruns, took_ms = tick_start.elapsed().as_secs_f64() * 1e3, "tick overran its period");
            }
        }
        if let Some(reason) = out.end {
            break reason;
        }
        // A real rover's only record of its path (the sim has the truth).
        if let Some(pose) = s.controller.pose().filter(|_| s.world.is_none()) {
            let moved = s
                .estimated_path
                .last()
                .is_none_or(|p| p.distance(pose.position) >= 1.0);
            if moved || ticks.is_multiple_of(5) {
                s.estimated_path.push(pose.position);
            }
        }
        if now >= s.time_limit_s {
            tracing::warn!(target: "mission", limit_s = s.time_limit_s, "time limit reached");
            break EndReason::Timeout;
        }
    };
    let mission_time_s = ticks.saturating_sub(1) as f64 * dt;
    s.robot
        .command_drive(crate::devices::DriveCommand::STOP, mission_time_s);
    let end = match s.world.clone() {
        Some(world) => {
            let end = sim_end(&mut s, world.clone(), mission_time_s);
            hooks.sim_track(&world.rover_path());
            end
        }
        None => estimated_end(&s),
    };
    // A rover that can drive up and pick up must really hold the CanSat;
    // partial missions (no arm, no drive) succeed by completing their task.
    let tasks = s.controller.tasks();
    let truth_required = tasks.pickup_with_arm && tasks.short_game;
    let mut verdict = crate::controller::verdict_of(reason, s.controller.given_up());
    if verdict.outcome == Outcome::Success && truth_required && !end.cansat_in_basket {
        tracing::warn!(target: "mission", "the controller finished but the CanSat is not in the basket");
        verdict.outcome = Outcome::ReturnedWithoutCansat;
        verdict.reason = Reason::CansatNotAboard;
    }
    tracing::info!(target: "mission", event = crate::event::Event::MissionOutcome.name(), outcome = verdict.outcome.name(), reason = verdict.reason.name(), "outcome");
    let stranded_at = (verdict.outcome == Outcome::Stranded)
        .then(|| s.controller.last_position())
        .flatten()
        .and_then(|p| s.zone.to_lat_lon(p).ok())
        .map(|l| [l.lat, l.lon]);
    let summary = Summary {
        run_id,
        seed: s.seed,
        outcome: verdict.outcome,
        reason: verdict.reason,
        stranded_at,
        mission_time_s,
        wall_time_s: wall_start.elapsed().as_secs_f64(),
        stop_distance_to_flag_m: end.stop_distance_to_flag_m,
        distance_travelled_m: end.distance_travelled_m,
        entered_no_go: end.entered_no_go,
        cansat_acquired: s.controller.cansat_acquired(),
        cansat_in_basket: end.cansat_in_basket,
        pickup_attempts: s.controller.pickup_attempts(),
        phases: s.controller.phases().to_vec(),
        ticks,
        tick_overruns: overruns,
        fence_interventions: s.controller.fence_interventions(),
    };
    tracing::info!(
        target: "mission",
        event = Event::RunEnded.name(),
        outcome = summary.outcome.name(),
        reason = summary.reason.name(),
        mission_time_s = summary.mission_time_s,
        distance_travelled_m = summary.distance_travelled_m,
        stop_distance_to_flag_m = summary.stop_distance_to_flag_m,
        cansat_in_basket = summary.cansat_in_basket,
        pickup_attempts = summary.pickup_attempts,
        ticks = summary.ticks,
        tick_overruns = summary.tick_overruns,
        "run ends"
    );
    summary
}

/// A real rover's drive goes behind the control-loop watchdog (see
/// [`crate::watchdog`]); a simulated one does not (its world steps in
/// mission time, and a stop from another thread would make runs differ).
pub(super) fn start_watchdog(s: &mut MissionSetup) -> Option<Arc<crate::watchdog::TickWatchdog>> {
    use crate::watchdog::{SystemClock, TickWatchdog};
    if s.world.is_some() {
        return None;
    }
    let Some(Device::Drive(drive)) = s.robot.take(DeviceKind::Drive) else {
        return None;
    };
    let (dog, watched) = TickWatchdog::new(drive, Arc::new(SystemClock::default()));
    s.robot.install(Device::Drive(Box::new(watched)));
    if let Err(e) = TickWatchdog::spawn(&dog) {
        tracing::error!(target: "mission", error = %e, "cannot start the control-loop watchdog");
    }
    Some(dog)
}

/// The run log's position record: the estimate, the raw GPS fix and the
/// bearing, so the track can be rebuilt from log.jsonl alone.
pub(super) fn log_position(t: &Telemetry, sensors: &crate::devices::Sensors) {
    let rover = t.rover.as_ref();
    let gps = t.devices.iter().find(|d| d.kind == DeviceKind::Gps);
    let fix = sensors.gps.as_ref();
    tracing::debug!(
        target: "mission",
        gps_lat = fix.map(|f| f.value.position.lat),
        gps_lon = fix.map(|f| f.value.position.lon),
        gps_alt_m = fix.map(|f| f.value.alt_m),
        gps_valid = fix.map(|f| f.valid),
        lat = rover.map(|r| r.lat),
        lon = rover.map(|r| r.lon),
        bearing_deg = rover.map(|r| r.bearing_deg),
        speed_mps = rover.map(|r| r.speed_mps),
        behavior = t.active_behavior,
        gps_status = gps.map(|g| match g.status {
            crate::devices::DeviceStatus::Ok => "ok",
            crate::devices::DeviceStatus::Stale => "stale",
            crate::devices::DeviceStatus::Failed => "failed",
            crate::devices::DeviceStatus::Absent => "absent",
        }),
        beacon = %t.beacon.state,
        "position"
    );
}

/// Applies a calibration to the camera blobfinder and reports the outcome.
pub(super) fn set_calibration(
    camera: Option<&SharedCameraBlobfinder>,
    hooks: &mut dyn MissionHooks,
    id: u64,
    calibration: &Calibration,
    profile: Option<String>,
) {
    let Some(mut camera) = camera.map(SharedCameraBlobfinder::lock) else {
        tracing::error!(target: "vision", id, "calibration refused: this rover has no camera blobfinder");
        return;
    };
    let error = camera
        .apply_calibration(calibration, profile)
        .err()
        .inspect(|e| tracing::error!(target: "vision", id, error = %e, "calibration refused"));
    let mut state = camera.calibration_state();
    state.last_outcome = Some(CalibrationOutcome { id, error });
    hooks.calibration(&state);
}

/// The simulator's truth, for the console's "show the real CanSat" toggle.
pub(super) fn sim_telemetry(world: &SimWorld, zone: UtmZone) -> SimTelemetry {
    let truth = world.truth();
    let ll = |p: Point| zone.to_lat_lon(p).ok().map(|l| [l.lat, l.lon]);
    SimTelemetry {
        rover: ll(truth.rover),
        cansat: ll(truth.cansat),
        cansat_alt_agl_m: truth.cansat_alt_agl_m,
        cansat_landed: truth.cansat_landed,
        cansat_in_basket: truth.cansat_carried,
    }
}
