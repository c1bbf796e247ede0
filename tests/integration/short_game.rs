//! The short game and the complete come-back mission (thesis chapter 4):
//! every row of Table 3-1 runs the partial mission its devices allow, the
//! complete mission succeeds for seeds 1-20 (also with the hills
//! distractor and the arm blown into view), a dropped CanSat is picked up
//! again, the spiral search finds a parachute behind the rover, and the
//! camera does not break determinism.

use super::support::*;
use rover::controller::outcome::{Outcome, Reason};
use rover::mission::Summary;
use std::sync::Mutex;

fn behaviours(s: &Summary) -> Vec<u8> {
    s.phases.iter().map(|p| p.behavior).collect()
}

/// Runs seeds on two threads and returns every failure's description.
fn run_seeds(
    scenario_name: &str,
    config_name: &str,
    seeds: &[u64],
    ok: impl Fn(&Summary) -> bool + Sync,
) -> Vec<String> {
    let scenario = scenario(scenario_name);
    let config = config(config_name);
    let runs = TempRuns::new(&format!("{scenario_name}-{config_name}"));
    let failures = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for chunk in seeds.chunks(seeds.len().div_ceil(2).max(1)) {
            let (scenario, config, runs, failures, ok) =
                (&scenario, &config, &runs, &failures, &ok);
            scope.spawn(move || {
                for &seed in chunk {
                    let s = run(scenario, config, seed, runs);
                    if !ok(&s) {
                        failures
                            .lock()
                            .expect("lock")
                            .push(format!("{scenario_name}/{config_name} seed {seed}: {s:?}"));
                    }
                }
            });
        }
    });
    failures.into_inner().expect("lock")
}

fn complete(s: &Summary) -> bool {
    s.outcome == Outcome::Success
        && s.cansat_in_basket
        && !s.entered_no_go
        && s.stop_distance_to_flag_m.is_some_and(|d| d <= 5.0)
        && behaviours(s).starts_with(&[1, 2])
        && behaviours(s).last() == Some(&3)
}

#[test]
fn the_complete_mission_succeeds_for_seeds_1_to_20() {
    let seeds: Vec<u64> = (1..=20).collect();
    let failures = run_seeds("white_lake", "stage_beacon", &seeds, complete);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn it_also_succeeds_with_the_hills_distractor_and_the_arm_in_view() {
    let seeds: Vec<u64> = (1..=8).collect();
    let failures = run_seeds("white_lake_hard", "stage_beacon", &seeds, complete);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_dropped_cansat_is_noticed_and_picked_up_again() {
    let failures = run_seeds("white_lake_drop", "stage_beacon", &[1, 2, 3], |s| {
        let b = behaviours(s);
        // Home (3) interrupted by the drop, back to the short game, home again.
        let went_back = b.windows(2).any(|w| w[0] == 3 && w[1] != 3);
        complete(s) && went_back && s.pickup_attempts >= 2
    });
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_table_3_1_row_runs_the_mission_its_devices_allow() {
    // opencv_blob: a camera (and arm) without a drive: it cannot move; it
    // tracks until the timeout and cycles the arm.
    let f = run_seeds("short_game", "opencv_blob", &[1], |s| {
        s.reason == Reason::Completed
            && s.distance_travelled_m < 0.5
            && behaviours(s) == [2]
            && s.pickup_attempts == 1
    });
    assert!(f.is_empty(), "{}", f.join("\n"));
    // blob: "just 2": drives to the parachute and picks it up.
    let f = run_seeds("short_game", "blob", &[1, 2], |s| {
        s.outcome == Outcome::Success && s.cansat_in_basket && behaviours(s) == [2]
    });
    assert!(f.is_empty(), "{}", f.join("\n"));
    // stage: 2 then 3, no beacon.
    let f = run_seeds("short_game", "stage", &[1, 2], |s| {
        s.outcome == Outcome::Success
            && s.cansat_in_basket
            && behaviours(s) == [2, 3]
            && s.stop_distance_to_flag_m.is_some_and(|d| d <= 5.0)
    });
    assert!(f.is_empty(), "{}", f.join("\n"));
    // gps_cmps: only 3.
    let f = run_seeds("white_lake", "gps_cmps", &[1], |s| {
        s.outcome == Outcome::Success && behaviours(s) == [3]
    });
    assert!(f.is_empty(), "{}", f.join("\n"));
    // gps_cmps_beacon: 1 then 3, assuming the CanSat acquired at the estimate.
    let f = run_seeds("white_lake", "gps_cmps_beacon", &[1], |s| {
        s.outcome == Outcome::Success
            && behaviours(s) == [1, 3]
            && s.cansat_acquired
            && s.pickup_attempts == 0
    });
    assert!(f.is_empty(), "{}", f.join("\n"));
    // all: 1 -> 2 -> 3.
    let f = run_seeds("white_lake", "all", &[1], complete);
    assert!(f.is_empty(), "{}", f.join("\n"));
}

#[test]
fn task_requests_narrow_a_run() {
    let scenario = scenario("white_lake");
    let mut cfg = config("stage_beacon");
    cfg.tasks.behaviors = Some(vec![1, 3]);
    let runs = TempRuns::new("narrow");
    let s = run(&scenario, &cfg, 1, &runs);
    assert_eq!(behaviours(&s), vec![1, 3], "{s:?}");
    assert_eq!(s.pickup_attempts, 0);
    assert_eq!(
        s.outcome,
        Outcome::Success,
        "a long game without pickup needs no basket: {s:?}"
    );
}

#[test]
fn the_spiral_search_finds_a_parachute_behind_the_rover() {
    let text = std::fs::read_to_string(repo("scenarios/short_game.toml")).expect("scenario");
    let facing_away = text.replacen("bearing_deg = 0", "bearing_deg = 210", 1);
    let path = repo("scenarios/short_game.toml");
    let scenario =
        rover::sim::Scenario::from_toml(&facing_away, &path.display().to_string()).expect("valid");
    let runs = TempRuns::new("spiral");
    let s = run(&scenario, &config("blob"), 1, &runs);
    assert_eq!(s.outcome, Outcome::Success, "{s:?}");
    assert!(s.cansat_in_basket);
    let log = std::fs::read_to_string(runs.0.join(&s.run_id).join("log.jsonl")).expect("log");
    assert!(
        log.contains("starting the spiral search"),
        "it searched first"
    );
}

#[test]
fn the_same_seed_gives_the_same_run_with_the_camera_on() {
    let scenario = scenario("short_game");
    let config = config("stage");
    let runs = TempRuns::new("camera-determinism");
    let strip = |s: Summary| {
        let mut v = serde_json::to_value(s).expect("json");
        let o = v.as_object_mut().expect("object");
        o.remove("wall_time_s");
        o.remove("run_id");
        v
    };
    assert_eq!(
        strip(run(&scenario, &config, 3, &runs)),
        strip(run(&scenario, &config, 3, &runs))
    );
}
