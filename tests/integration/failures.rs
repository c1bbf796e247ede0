//! The 2007 field failures (thesis chapter 4, issue 12's table), one
//! scenario each in `scenarios/failure_*.toml`, run with the complete rover
//! (`configs/all.toml`) over a few seeds: each ends the way the scenario
//! says, and no run ever enters a no-go cell.

use super::support::*;
use rover::controller::config::RoverConfig;
use rover::controller::outcome::{Outcome, Reason};
use rover::devices::DeviceKind;
use rover::mission::Summary;
use std::sync::Mutex;

/// Seeds 1-3, or 1-N with `COMEBACK_FAILURE_SEEDS=N` (to measure the
/// table over more seeds).
fn seeds() -> Vec<u64> {
    let n = std::env::var("COMEBACK_FAILURE_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3u64);
    (1..=n.max(1)).collect()
}

/// Runs `name` with `config` over `SEEDS` in parallel; `check` says what
/// is wrong with a run (None: as expected). Every run must stay out of the
/// no-go zones, and a run that came home must stop within 5 m of the flag.
fn expect(name: &str, config: &RoverConfig, check: impl Fn(&Summary) -> Option<String> + Sync) {
    let scenario = scenario(name);
    let runs = TempRuns::new(name);
    let failures = Mutex::new(Vec::new());
    let seeds = seeds();
    std::thread::scope(|scope| {
        for chunk in seeds.chunks(seeds.len().div_ceil(3)) {
            let (scenario, runs, failures, check) = (&scenario, &runs, &failures, &check);
            scope.spawn(move || {
              for &seed in chunk {
                let s = run(scenario, config, seed, runs);
                let mut wrong = Vec::new();
                if s.entered_no_go {
                    wrong.push("entered a no-go cell".to_string());
                }
                if s.outcome.reached_home() && !s.stop_distance_to_flag_m.is_some_and(|d| d <= 5.0) {
                    wrong.push(format!("stopped {:?} m from the flag", s.stop_distance_to_flag_m));
                }
                wrong.extend(check(&s));
                if !wrong.is_empty() {
                    failures.lock().expect("lock").push(format!(
                        "{name} seed {seed}: {} ({:?} {:?} after {:.0} s, stop {:?} m, attempts {}, {} phases)",
                        wrong.join("; "),
                        s.outcome,
                        s.reason,
                        s.mission_time_s,
                        s.stop_distance_to_flag_m,
                        s.pickup_attempts,
                        s.phases.len()
                    ));
                }
              }
            });
        }
    });
    let failures = failures.into_inner().expect("lock");
    assert!(
        failures.is_empty(),
        "{name}: {} of {} runs not as expected:\n{}",
        failures.len(),
        seeds.len(),
        failures.join("\n")
    );
}

fn outcome_is(outcome: Outcome, reason: Reason) -> impl Fn(&Summary) -> Option<String> + Sync {
    move |s| {
        (s.outcome != outcome || s.reason != reason)
            .then(|| format!("expected {outcome:?} ({reason:?})"))
    }
}

fn success(s: &Summary) -> Option<String> {
    (s.outcome != Outcome::Success || !s.cansat_in_basket)
        .then(|| "expected success with the CanSat in the basket".to_string())
}

#[test]
fn compass_90_degrees_off_from_the_start_is_found_and_learned() {
    expect("failure_compass_bias_start", &config("all"), success);
}

#[test]
fn compass_off_a_surveyed_start_bearing_holds_the_rover_then_it_sets_off_on_that_bearing() {
    expect("failure_compass_bias_surveyed", &config("all"), success);
    // What the team sees: the hold at the start, then the distrust, and no
    // motion before it (seed 1).
    let runs = TempRuns::new("surveyed-start");
    let s = run(
        &scenario("failure_compass_bias_surveyed"),
        &config("all"),
        1,
        &runs,
    );
    let log = std::fs::read_to_string(runs.0.join(&s.run_id).join("log.jsonl")).expect("log");
    let records: Vec<serde_json::Value> = log
        .lines()
        .map(|l| serde_json::from_str(l).expect("a log line is JSON"))
        .collect();
    let event_at = |name: &str| {
        records
            .iter()
            .find(|r| r["event"] == name)
            .unwrap_or_else(|| panic!("seed 1: no {name} event"))
    };
    let held = event_at("start_bearing_disagrees");
    let by = held["by_deg"].as_f64().expect("by_deg");
    assert!(
        (by - 90.0).abs() < 10.0,
        "seed 1: compass {by} deg off, its bias is 90"
    );
    assert!(
        held["t"].as_f64().expect("t") < 0.5,
        "seed 1: held at once: {held}"
    );
    let distrusted = event_at("heading_source");
    assert_eq!(
        distrusted["why"],
        "compass disagrees with the surveyed start bearing"
    );
    let t = distrusted["t"].as_f64().expect("t");
    assert!(
        (19.5..21.0).contains(&t),
        "seed 1: set off after the 20 s hold, at {t}"
    );
    let moved_before = records.iter().any(|r| {
        r["msg"] == "actuator command"
            && r["t"].as_f64().is_some_and(|rt| rt < t)
            && r["speed"].as_f64().is_some_and(|v| v != 0.0)
    });
    assert!(
        !moved_before,
        "seed 1: the rover moved before the hold ended"
    );
}

#[test]
fn compass_reset_mid_run_is_caught_and_never_drives_into_the_zone() {
    expect("failure_compass_reset_midrun", &config("all"), success);
}

#[test]
fn compass_45_degrees_off_succeeds_without_crossing_the_zone() {
    expect("failure_compass_bias_45", &config("all"), success);
}

#[test]
fn a_cansat_landing_off_the_map_is_fetched_around_the_zone() {
    expect("failure_strong_wind", &config("all"), success);
}

#[test]
fn a_cansat_inside_a_zone_is_reported_unreachable_and_the_rover_comes_home() {
    expect(
        "failure_cansat_in_zone",
        &config("all"),
        outcome_is(Outcome::ReturnedWithoutCansat, Reason::CansatUnreachable),
    );
}

#[test]
fn a_parachute_lying_beside_the_cansat_is_passed_by_and_the_can_picked_up() {
    // The canopy lies 2 m downwind of the can: the rover comes at it from
    // upwind and grabs short of it (the 2007 rover grabbed the fabric).
    expect("failure_chute_offset", &config("all"), success);
}

#[test]
fn a_camera_dead_mid_mission_finishes_as_the_gps_cmps_beacon_row_and_comes_home() {
    expect(
        "failure_camera_dead",
        &config("all"),
        outcome_is(Outcome::ReturnedWithoutCansat, Reason::CameraLost),
    );
}

#[test]
fn a_dead_arm_sends_the_rover_home() {
    expect(
        "failure_arm_dead",
        &config("all"),
        outcome_is(Outcome::ReturnedWithoutCansat, Reason::ArmLost),
    );
}

#[test]
fn a_cansat_dropped_without_a_basket_sensor_is_noticed_and_fetched_again() {
    // The complete rover without its basket sensor, as all_hardware.
    let mut cfg = config("all");
    cfg.devices.remove(&DeviceKind::Basket);
    expect("failure_drop_no_basket", &cfg, success);
}

/// The fence guard alone (issue 13): the planner switched off, so the
/// behaviours drive straight at the CanSat across the no-go line, pushed
/// further by a wrong compass or the wind. The guard must hold the rover
/// out, and a minute held back means the CanSat is unreachable.
fn without_the_planner() -> RoverConfig {
    let mut c = config("all");
    c.tasks.astar = false;
    c
}

fn held_back_and_given_up(s: &Summary) -> Option<String> {
    outcome_is(Outcome::ReturnedWithoutCansat, Reason::CansatUnreachable)(s)
        .or_else(|| (s.fence_interventions == 0).then(|| "the fence guard never acted".to_string()))
}

#[test]
fn without_a_planner_the_fence_alone_keeps_the_rover_out_of_the_zone() {
    expect("white_lake", &without_the_planner(), held_back_and_given_up);
}

#[test]
fn without_a_planner_a_wrong_compass_or_the_wind_cannot_push_it_in() {
    expect(
        "failure_compass_bias_45",
        &without_the_planner(),
        held_back_and_given_up,
    );
    expect(
        "failure_strong_wind",
        &without_the_planner(),
        held_back_and_given_up,
    );
}
