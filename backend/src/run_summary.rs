//! A finished run's summary on stdout (`sim --headless`, and `sim`/`run`
//! when the mission ends while serving), and the exit status it means.

use crate::Exit;

/// Prints the summary (one JSON line with `json`), and maps the outcome to the exit.
pub fn print_summary(
    summary: &rover::mission::Summary,
    json: bool,
    runs_dir: &std::path::Path,
) -> Exit {
    if json {
        match serde_json::to_string(&summary) {
            Ok(line) => println!("{line}"),
            Err(e) => return Exit::BadInput(format!("summary: {e}")),
        }
    } else {
        println!(
            "run {}: {} ({}) after {:.0} s of mission time in {:.2} s; stopped {} from the flag; travelled {:.0} m; entered no-go: {}; log: {}/{}/log.jsonl",
            summary.run_id,
            summary.outcome.name(),
            summary.reason.name(),
            summary.mission_time_s,
            summary.wall_time_s,
            summary.stop_distance_to_flag_m.map_or("?".into(), |d| format!("{d:.1} m")),
            summary.distance_travelled_m,
            summary.entered_no_go,
            runs_dir.display(),
            summary.run_id
        );
    }
    if summary.outcome == rover::controller::outcome::Outcome::Success {
        Exit::Success
    } else {
        Exit::Failure
    }
}
