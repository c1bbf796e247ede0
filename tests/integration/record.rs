//! The run record (`run.mcap`) of whole simulated missions: every tick's
//! inputs, decisions and telemetry are in it, a file cut short still reads,
//! the exports hold the track, and replaying the record through a fresh
//! controller with the recorded config gives the recorded commands exactly
//! (with another config, the first differing tick is found).

use crate::support::{config, run, scenario, TempRuns};
use rover::record::reader::RunRecord;
use rover::record::replay::replay;
use rover::record::{export, topics};
use serde_json::Value;

fn record_of(runs: &TempRuns, run_id: &str) -> (std::path::PathBuf, RunRecord) {
    let path = runs.0.join(run_id).join("run.mcap");
    let record = RunRecord::open(&path, None).expect("the record reads");
    (path, record)
}

#[test]
fn a_short_game_record_has_every_tick_frames_and_positions_and_replays_exactly() {
    let runs = TempRuns::new("record-short");
    let seed = 3;
    let summary = run(&scenario("short_hil"), &config("all"), seed, &runs);
    assert_eq!(
        summary.outcome,
        rover::controller::outcome::Outcome::Success,
        "seed {seed}: {summary:?}"
    );
    let (path, record) = record_of(&runs, &summary.run_id);
    assert!(
        record.stopped.is_none(),
        "seed {seed}: {:?}",
        record.stopped
    );
    let count = |t: &str| record.counts.get(t).copied().unwrap_or(0);
    for topic in [
        topics::INPUT,
        topics::OUTPUT,
        topics::TELEMETRY,
        topics::TRUTH,
    ] {
        assert_eq!(count(topic), summary.ticks, "seed {seed}: {topic}");
    }
    assert_eq!(count(topics::SUMMARY), 1);
    assert!(
        count(topics::ESTIMATE) > summary.ticks / 2,
        "{:?}",
        record.counts
    );
    assert!(
        count(topics::GPS) > 0 && count(topics::LOG) > 10,
        "{:?}",
        record.counts
    );
    // Frames only while the camera was read, at most 2 a mission second.
    let frames = count(topics::CAMERA);
    assert!(frames > 0, "seed {seed}: no frame recorded");
    assert!(
        (frames as f64) <= summary.mission_time_s * 2.0 + 1.0,
        "{frames} frames in {} s",
        summary.mission_time_s
    );
    let (_, frame) = record.json(topics::CAMERA).next().expect("a frame");
    assert_eq!(frame["format"], "jpeg");
    assert!(
        frame["data"]
            .as_str()
            .is_some_and(|d| d.starts_with("/9j/")),
        "JPEG, base64"
    );
    let mission = record.mission.as_ref().expect("run metadata");
    assert_eq!(mission.run_id, summary.run_id);
    assert_eq!(mission.seed, seed);
    assert_eq!(mission.kind, "sim");
    let recorded_summary: Value = record.json(topics::SUMMARY).next().expect("summary").1;
    assert_eq!(recorded_summary["ticks"], summary.ticks);

    let report =
        replay(&record, &record.config().expect("config"), "recorded", 0.0).expect("replays");
    assert!(
        report.identical(),
        "seed {seed}: replay differs: {:?}",
        report.first_difference
    );
    assert_eq!(report.recorded_ticks as u64, summary.ticks);
    assert_eq!(report.recorded_timeline, report.replayed_timeline);
    assert_eq!(report.replayed_end.as_deref(), Some("completed"));

    // What if the rover were slower: the decisions part ways.
    let mut slower = config("all");
    slower.actuator.max_speed *= 0.5;
    let what_if = replay(&record, &slower, "slower", 1e-6).expect("replays");
    let first = what_if
        .first_difference
        .expect("a slower rover decides otherwise");
    assert!(first.what.contains(&"drive"), "{first:?}");

    // Cut short as by a power loss: what was flushed still reads.
    let bytes = std::fs::read(&path).expect("record bytes");
    let cut = RunRecord::from_bytes(&bytes[..bytes.len() * 2 / 3], None).expect("reads");
    let inputs = cut.inputs().expect("complete inputs");
    assert!(
        !inputs.is_empty() && (inputs.len() as u64) < summary.ticks,
        "{} of {} ticks",
        inputs.len(),
        summary.ticks
    );
    assert!(cut.stopped.is_some());
    assert_eq!(inputs[..], record.inputs().expect("inputs")[..inputs.len()]);
}

#[test]
fn exports_hold_the_track_by_behaviour_and_one_csv_row_per_tick() {
    let runs = TempRuns::new("record-exports");
    let summary = run(&scenario("short_hil"), &config("all"), 1, &runs);
    let (_, record) = record_of(&runs, &summary.run_id);
    let (segments, waypoints) = export::track(&record);
    let names: Vec<&str> = waypoints.iter().map(|w| w.name).collect();
    assert_eq!(names, ["CanSat estimate", "Pickup", "Flag"]);
    let behaviours: Vec<Option<u8>> = segments.iter().map(|s| s[0].behavior).collect();
    let phases: Vec<Option<u8>> = summary.phases.iter().map(|p| Some(p.behavior)).collect();
    assert_eq!(behaviours, phases, "one segment per phase");
    let gpx = export::gpx(&record);
    assert_eq!(gpx.matches("<wpt ").count(), 3);
    assert_eq!(gpx.matches("<trkseg>").count(), segments.len());
    let csv = export::csv(&record);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], export::CSV_COLUMNS.join(","));
    assert_eq!(lines.len() as u64, summary.ticks + 1);
    assert!(lines[1..]
        .iter()
        .all(|l| l.split(',').count() == export::CSV_COLUMNS.len()));
    let kml = export::kml(&record);
    assert_eq!(kml.matches("<Point>").count(), 3);

    // The run log has the track too, and a summary of fields, not a string.
    let log = std::fs::read_to_string(runs.0.join(&summary.run_id).join("log.jsonl")).expect("log");
    let records: Vec<Value> = log
        .lines()
        .map(|l| serde_json::from_str(l).expect("json line"))
        .collect();
    let positions: Vec<&Value> = records.iter().filter(|r| r["msg"] == "position").collect();
    assert!(positions.len() as f64 >= summary.mission_time_s * 0.9);
    assert!(positions
        .iter()
        .any(|p| p["lat"].is_f64() && p["gps_lat"].is_f64() && p["bearing_deg"].is_f64()));
    let end = records
        .iter()
        .find(|r| r["event"] == "run_ended")
        .expect("run_ended event");
    assert_eq!(end["outcome"], "success");
    assert_eq!(end["ticks"], summary.ticks);
}

#[test]
fn a_long_game_with_the_planner_replays_to_the_same_commands() {
    let runs = TempRuns::new("record-long");
    let seed = 2;
    let summary = run(
        &scenario("white_lake"),
        &config("gps_cmps_beacon"),
        seed,
        &runs,
    );
    let (_, record) = record_of(&runs, &summary.run_id);
    let report = replay(&record, &config("gps_cmps_beacon"), "shipped", 0.0).expect("replays");
    assert!(
        report.identical(),
        "seed {seed}: {} ticks differ, first {:?}",
        report.differing_ticks,
        report.first_difference
    );
}

#[test]
fn a_hold_for_the_surveyed_start_bearing_replays_from_the_record() {
    // The surveyed bearing travels in the record's mission: without it the
    // replayed rover would set off at once instead of holding 20 s.
    let runs = TempRuns::new("record-start-bearing");
    let seed = 1;
    let cfg = config("gps_cmps_beacon");
    let summary = run(
        &scenario("failure_compass_bias_surveyed"),
        &cfg,
        seed,
        &runs,
    );
    assert_eq!(
        summary.phases.first().map(|p| p.start_s),
        Some(20.0),
        "seed {seed}: held 20 s"
    );
    let (_, record) = record_of(&runs, &summary.run_id);
    let report = replay(&record, &cfg, "shipped", 0.0).expect("replays");
    assert!(
        report.identical(),
        "seed {seed}: {} ticks differ, first {:?}",
        report.differing_ticks,
        report.first_difference
    );
}
