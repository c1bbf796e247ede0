//! `comeback campaign` as a script uses it: one JSON line per run in seed
//! order, a final report line, report.json and report.html; the lines
//! depend on the seeds only, not on how many jobs ran them.

use crate::common::{repo, scratch};

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

fn comeback(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_comeback"))
        .args(args)
        .current_dir(repo(""))
        .output()
        .expect("comeback runs")
}

fn campaign(out: &Path, jobs: &str) -> (Vec<Value>, Value) {
    let out_s = out.to_str().expect("utf8");
    let o = comeback(&[
        "campaign",
        "--runs",
        "3",
        "--jobs",
        jobs,
        "--profile",
        "field",
        "--faults",
        "thesis",
        "--seed-base",
        "11",
        // A complete mission in under three minutes of mission time: the
        // campaign's checks without a campaign's cost.
        "--scenario",
        "scenarios/short_hil.toml",
        "--out",
        out_s,
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "stderr: {stderr}");
    let text = String::from_utf8_lossy(&o.stdout);
    let mut lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    assert_eq!(lines.len(), 4, "3 runs and a report: {text}");
    let report = lines.pop().expect("report line");
    (lines, report)
}

/// A run line without what depends on the machine.
fn stable(mut v: Value) -> Value {
    if let Value::Object(o) = &mut v {
        o.remove("wall_time_s");
    }
    v
}

#[test]
fn campaign_lines_depend_on_the_seeds_only() {
    let (a_dir, b_dir) = (scratch("campaign", "a"), scratch("campaign", "b"));
    let (a, report) = campaign(&a_dir, "1");
    let (b, _) = campaign(&b_dir, "2");
    let seeds: Vec<u64> = a
        .iter()
        .map(|l| l["seed"].as_u64().expect("seed"))
        .collect();
    assert_eq!(seeds, vec![11, 12, 13], "seed order");
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            stable(x.clone()),
            stable(y.clone()),
            "seed {} differs with 2 jobs",
            x["seed"]
        );
        assert_eq!(x["kind"], "run");
        for key in [
            "fault",
            "expected",
            "outcome",
            "as_expected",
            "stop_distance_to_flag_m",
            "entered_no_go",
            "reproduce",
        ] {
            assert!(x.get(key).is_some(), "run line lacks {key}: {x}");
        }
        let reproduce = x["reproduce"].as_str().expect("command");
        assert!(
            reproduce.contains(&format!("--seed-base {}", x["seed"]))
                && reproduce.contains("--scenario scenarios/short_hil.toml"),
            "{reproduce}"
        );
    }
    // The report line counts what the run lines say.
    assert_eq!(report["kind"], "report");
    assert_eq!(report["runs"], 3);
    let successes = a.iter().filter(|l| l["outcome"] == "success").count();
    assert_eq!(report["success_all"]["k"].as_u64(), Some(successes as u64));
    let no_go = a.iter().filter(|l| l["entered_no_go"] == true).count();
    assert_eq!(report["no_go_entries"].as_u64(), Some(no_go as u64));
    assert!(report["success_possible"]["ci95"].is_array());
    assert!(report["missions_per_s"].as_f64().expect("rate") > 0.0);
    // The files.
    let json: Value = serde_json::from_str(
        &std::fs::read_to_string(a_dir.join("report.json")).expect("report.json"),
    )
    .expect("report.json parses");
    let runs = json["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 3);
    assert!(runs
        .iter()
        .all(|r| r["track"].as_array().is_some_and(|t| t.len() > 10)));
    let html = std::fs::read_to_string(a_dir.join("report.html")).expect("report.html");
    assert!(html.starts_with("<!doctype html>"));
    assert_eq!(html.matches("<path d=\"M").count(), 3, "a track per run");
    assert!(html.contains("class=\"hist\""));
    // A run that did not end as expected left its world to re-run.
    for line in a.iter().filter(|l| l["as_expected"] == false) {
        let f = a_dir.join(format!("failures/seed-{}.toml", line["seed"]));
        assert!(f.exists(), "{} missing", f.display());
    }
    let _ = std::fs::remove_dir_all(a_dir);
    let _ = std::fs::remove_dir_all(b_dir);
}

#[test]
fn campaign_refuses_bad_arguments() {
    let out = scratch("campaign", "bad");
    let out_s = out.to_str().expect("utf8");
    for (args, names) in [
        (vec!["--runs", "0"], "--runs"),
        (vec!["--profile", "moon"], "--profile"),
        (vec!["--jobs", "0"], "--jobs"),
        (
            vec!["--scenario", "/nonexistent/x.toml"],
            "/nonexistent/x.toml",
        ),
    ] {
        let mut all = vec!["campaign", "--out", out_s];
        all.extend(args);
        let o = comeback(&all);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{all:?}: {stderr}");
        assert!(stderr.contains(names), "{all:?}: {stderr}");
        assert!(o.stdout.is_empty(), "{all:?} printed on stdout");
    }
    let _ = std::fs::remove_dir_all(out);
}
