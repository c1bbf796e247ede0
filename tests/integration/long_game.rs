//! The long game of the thesis's final tests (chapter 4) in simulation:
//! wait for the beacon, drive to the CanSat around the no-go line, return
//! to the flag and stop within 5 m of it, never entering a blocked cell.

use super::support::*;
use std::sync::Mutex;

#[test]
fn long_game_succeeds_for_seeds_1_to_20_without_entering_a_zone() {
    let scenario = scenario("white_lake");
    let config = config("gps_cmps_beacon");
    let runs = TempRuns::new("long-game");
    let failures = Mutex::new(Vec::new());
    let seeds: Vec<u64> = (1..=20).collect();
    std::thread::scope(|scope| {
        for chunk in seeds.chunks(10) {
            let (scenario, config, runs, failures) = (&scenario, &config, &runs, &failures);
            scope.spawn(move || {
                for &seed in chunk {
                    let s = run(scenario, config, seed, runs);
                    let behaviours: Vec<u8> = s.phases.iter().map(|p| p.behavior).collect();
                    let ok = s.outcome == rover::controller::outcome::Outcome::Success
                        && !s.entered_no_go
                        && s.cansat_acquired
                        && s.stop_distance_to_flag_m.is_some_and(|d| d <= 5.0)
                        && behaviours == vec![1, 3];
                    if !ok {
                        failures.lock().expect("lock").push(format!(
                            "seed {seed}: {:?} {:?}, stop {:?} m, no-go {}, acquired {}, phases {:?}",
                            s.outcome,
                            s.reason,
                            s.stop_distance_to_flag_m,
                            s.entered_no_go,
                            s.cansat_acquired,
                            s.phases
                        ));
                    }
                }
            });
        }
    });
    let failures = failures.into_inner().expect("lock");
    assert!(failures.is_empty(), "failed runs:\n{}", failures.join("\n"));
}

#[test]
fn same_seed_gives_the_same_run() {
    let scenario = scenario("white_lake");
    let config = config("gps_cmps_beacon");
    let runs = TempRuns::new("determinism");
    let strip = |mut v: serde_json::Value| {
        let o = v.as_object_mut().expect("object");
        o.remove("wall_time_s");
        o.remove("run_id");
        v
    };
    let a = strip(serde_json::to_value(run(&scenario, &config, 5, &runs)).expect("json"));
    let b = strip(serde_json::to_value(run(&scenario, &config, 5, &runs)).expect("json"));
    assert_eq!(a, b, "seed 5 twice");
    let c = strip(serde_json::to_value(run(&scenario, &config, 6, &runs)).expect("json"));
    assert_ne!(a, c, "seeds 5 and 6 should differ");
}

#[test]
fn the_run_log_records_the_decisions() {
    let scenario = scenario("white_lake");
    let config = config("gps_cmps_beacon");
    let runs = TempRuns::new("runlog");
    let s = run(&scenario, &config, 2, &runs);
    let text =
        std::fs::read_to_string(runs.0.join(&s.run_id).join("log.jsonl")).expect("log written");
    let records: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad log line {l:?}: {e}")))
        .collect();
    let has = |component: &str, msg: &str| {
        records.iter().any(|r| {
            r["component"] == component && r["msg"].as_str().is_some_and(|m| m.contains(msg))
        })
    };
    assert!(
        has("self_config", "decision"),
        "self-configuration decisions are logged"
    );
    assert!(has("waypoint_tracker", "TENTATIVE -> GOOD"));
    assert!(has("astar_search_map", "planned"));
    // The turning points carry their event name (the console reads it).
    let fired = |event: &str| records.iter().any(|r| r["event"] == event);
    for event in [
        "run_started",
        "behavior_changed",
        "cansat_acquired",
        "mission_ended",
        "run_ended",
    ] {
        assert!(fired(event), "no {event} event in the run log");
    }
    let change = records
        .iter()
        .find(|r| r["event"] == "behavior_changed")
        .expect("a behaviour change");
    assert!(
        change["to"].is_u64() && change["holding"].is_string(),
        "{change}"
    );
    // Log fields are values, never Rust's Debug text.
    for r in &records {
        let text = r.to_string();
        assert!(
            !text.contains("Preconditions {") && !text.contains("Some("),
            "a Debug-formatted field: {r}"
        );
    }
    let mut last_t = 0.0;
    for r in &records {
        let t = r["t"].as_f64().expect("t is a number");
        assert!(t >= last_t, "mission time never goes back");
        last_t = t;
        for key in ["wall", "level", "component", "msg"] {
            assert!(r.get(key).is_some(), "record lacks {key}: {r}");
        }
    }
}
