//! Golden run summaries: the same seeds give the same runs from one commit
//! to the next. A refactoring must leave `tests/data/golden/summaries.json`
//! as it is; a change of behaviour on purpose re-blesses it in the same
//! commit (`COMEBACK_BLESS=1 cargo test -p comeback-tests golden`) and says
//! why in the commit message.
//!
//! Left out of the comparison: `wall_time_s`, `run_id` and `tick_overruns`,
//! which measure the machine, not the rover.

use super::support::*;
use serde_json::{Map, Value};
use std::collections::BTreeMap;

/// (scenario, config, seed): the kind world, the hard world, the field
/// world and two of the 2007 failures, with every device set shipped.
const RUNS: [(&str, &str, u64); 8] = [
    ("white_lake", "gps_cmps_beacon", 1),
    ("white_lake", "gps_cmps_beacon", 2),
    ("white_lake_hard", "all", 3),
    ("white_lake_field", "all", 1),
    ("short_game", "blob", 1),
    ("white_lake_drop", "all", 2),
    ("failure_compass_reset_midrun", "all", 1),
    ("failure_chute_offset", "all", 1),
];

fn golden_path() -> std::path::PathBuf {
    repo("tests/data/golden/summaries.json")
}

fn summary_of(name: &str, config_name: &str, seed: u64, runs: &TempRuns) -> Value {
    let s = run(&scenario(name), &config(config_name), seed, runs);
    let mut v = serde_json::to_value(&s).expect("summary serialises");
    let o = v.as_object_mut().expect("summary is an object");
    for machine_dependent in ["wall_time_s", "run_id", "tick_overruns"] {
        o.remove(machine_dependent);
    }
    v
}

/// The paths where two summaries differ, each with both values.
fn differences(path: &str, want: &Value, got: &Value, out: &mut Vec<String>) {
    match (want, got) {
        (Value::Object(a), Value::Object(b)) => {
            let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
            for k in keys {
                let (x, y) = (
                    a.get(k).unwrap_or(&Value::Null),
                    b.get(k).unwrap_or(&Value::Null),
                );
                differences(&format!("{path}.{k}"), x, y, out);
            }
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => {
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                differences(&format!("{path}[{i}]"), x, y, out);
            }
        }
        _ if want != got => out.push(format!("{path}: golden {want}, now {got}")),
        _ => {}
    }
}

#[test]
fn the_golden_seeds_give_the_golden_summaries() {
    let runs = TempRuns::new("golden");
    let got: BTreeMap<String, Value> = std::thread::scope(|scope| {
        let handles: Vec<_> = RUNS
            .chunks(RUNS.len().div_ceil(3))
            .map(|chunk| {
                let runs = &runs;
                scope.spawn(move || {
                    chunk
                        .iter()
                        .map(|&(name, cfg, seed)| {
                            (
                                format!("{name} {cfg} seed {seed}"),
                                summary_of(name, cfg, seed, runs),
                            )
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a golden run panicked"))
            .collect()
    });
    let path = golden_path();
    if std::env::var_os("COMEBACK_BLESS").is_some() {
        let map: Map<String, Value> = got.into_iter().collect();
        std::fs::create_dir_all(path.parent().expect("parent")).expect("golden dir");
        let text = serde_json::to_string_pretty(&Value::Object(map)).expect("json") + "\n";
        std::fs::write(&path, text).expect("write golden summaries");
        return;
    }
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (bless with COMEBACK_BLESS=1)", path.display()));
    let want: BTreeMap<String, Value> =
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut wrong = Vec::new();
    for key in want
        .keys()
        .chain(got.keys())
        .collect::<std::collections::BTreeSet<_>>()
    {
        match (want.get(key), got.get(key)) {
            (Some(w), Some(g)) => differences(key, w, g, &mut wrong),
            (None, Some(_)) => wrong.push(format!("{key}: run but not in the golden file")),
            (Some(_), None) => wrong.push(format!("{key}: in the golden file but not run")),
            (None, None) => {}
        }
    }
    assert!(
        wrong.is_empty(),
        "the runs differ from {} (if on purpose, re-bless with COMEBACK_BLESS=1 and say why):\n{}",
        path.display(),
        wrong.join("\n")
    );
}
