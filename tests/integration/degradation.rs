//! Degradation (thesis 3.2.3) and the other ways a mission ends: a device
//! that fails for a while, one that never comes back, the time limit.

use super::support::*;
use rover::controller::outcome::{Outcome, Reason};
use rover::sim::Scenario;

fn white_lake_with(extra: &str) -> Scenario {
    let text = std::fs::read_to_string(repo("scenarios/white_lake.toml")).expect("scenario");
    let path = repo("scenarios/white_lake.toml");
    Scenario::from_toml(&format!("{text}\n{extra}\n"), &path.display().to_string())
        .expect("valid scenario")
}

#[test]
fn a_gps_outage_mid_drive_is_ridden_out() {
    // The GPS line drops for 30 s while the rover drives out (about t = 600 s).
    let scenario = white_lake_with(
        "[[faults]]\ndevice = \"gps\"\nat_s = 620\nduration_s = 30\nkind = \"error\"\n",
    );
    let runs = TempRuns::new("gps-outage");
    let s = run(&scenario, &config("gps_cmps_beacon"), 1, &runs);
    assert_eq!(s.outcome, Outcome::Success, "{s:?}");
    assert!(!s.entered_no_go, "{s:?}");
    let log = std::fs::read_to_string(runs.0.join(&s.run_id).join("log.jsonl")).expect("log");
    assert!(
        log.contains("needed devices failed or silent: holding still"),
        "the outage is logged"
    );
    assert!(log.contains("needed devices are back"), "and the recovery");
}

#[test]
fn a_compass_that_never_returns_ends_the_mission_with_device_failure() {
    let scenario =
        white_lake_with("[[faults]]\ndevice = \"compass\"\nat_s = 650\nkind = \"error\"\n");
    let runs = TempRuns::new("compass-gone");
    let s = run(&scenario, &config("gps_cmps_beacon"), 1, &runs);
    assert_eq!(s.reason, Reason::DeviceFailure, "{s:?}");
    assert_eq!(s.outcome, Outcome::Stranded);
    assert!(
        s.stranded_at.is_some(),
        "a stranded rover says where: {s:?}"
    );
    // It held still rather than driving blind: the timeout is 120 s.
    assert!(
        s.mission_time_s > 650.0 + 120.0 && s.mission_time_s < 650.0 + 125.0,
        "{s:?}"
    );
}

#[test]
fn a_short_time_limit_sends_the_rover_home_on_its_time_budget() {
    let text = std::fs::read_to_string(repo("scenarios/white_lake.toml")).expect("scenario");
    let text = text.replace("time_limit_s = 3600", "time_limit_s = 300");
    let scenario = Scenario::from_toml(
        &text,
        &repo("scenarios/white_lake.toml").display().to_string(),
    )
    .expect("valid");
    let runs = TempRuns::new("timeout");
    let s = run(&scenario, &config("gps_cmps_beacon"), 1, &runs);
    // Still waiting for the beacon at the start when the time left is
    // what the drive home needs (none) plus the margin: it ends there.
    assert_eq!(s.outcome, Outcome::ReturnedWithoutCansat, "{s:?}");
    assert_eq!(s.reason, Reason::TimeBudget, "{s:?}");
    assert!(s.mission_time_s < 300.0, "before the limit: {s:?}");
    let behaviours: Vec<u8> = s.phases.iter().map(|p| p.behavior).collect();
    assert_eq!(
        behaviours,
        [1, 3],
        "from waiting for the beacon to home: {s:?}"
    );
}
