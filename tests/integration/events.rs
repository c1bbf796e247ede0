//! Every run-log event (`rover::event::Event`) made to fire by a simulated
//! mission, and read back from the run log (`runs/<id>/log.jsonl`) as a
//! user reads it: a record with the event's name in `event`, carrying the
//! fields docs/api.md lists for it, with the values the run's summary says.
//!
//! No event can be added without a run here: `fires_in` and `fields`
//! match on every variant (a new one does not compile until it is given a
//! run and its fields), the one test runs every `Event::ALL` entry, and
//! docs/api.md's table must name the same events with the same fields.

use super::support::*;
use rover::controller::config::RoverConfig;
use rover::controller::outcome::{Outcome, Reason};
use rover::devices::DeviceKind;
use rover::event::Event;
use rover::mission::{run_sim_with, Headless, MissionCommand, MissionHooks, RunOptions, Summary};
use rover::sim::Scenario;
use serde_json::Value;
use std::collections::BTreeSet;
use std::sync::Mutex;

/// The missions that, between them, fire every event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Run {
    /// `white_lake`, `gps_cmps_beacon`: the plain long game, home with it.
    LongGame,
    /// The long game with an operator: E-STOP on tick 40, cleared on
    /// tick 80, aborted on tick 120.
    Estop,
    /// `failure_arm_dead`, `all`: the arm lost at the start.
    ArmDead,
    /// `failure_drop_no_basket`, `all` without its basket sensor: the
    /// CanSat falls out on the way home.
    DropNoBasket,
    /// `failure_compass_bias_surveyed`, `all`: the compass 90 degrees off
    /// the surveyed start bearing.
    CompassBias,
    /// `white_lake`, `all` with the planner off: the fence guard alone
    /// holds the rover back from the no-go line.
    NoPlanner,
    /// `white_lake` with the rover starting on the no-go line.
    StartInZone,
    /// `white_lake` with the flag inside a fenced-off square
    /// (tests/data/events/flag_fenced.json): the CanSat is fetched, but
    /// no path leads home.
    FlagFenced,
    /// `white_lake`, `gps_cmps_beacon` with a one-node planner budget:
    /// every first search runs out, the retry's 100 000 nodes find it.
    TinyBudget,
}

const RUNS: [Run; 9] = [
    Run::LongGame,
    Run::Estop,
    Run::ArmDead,
    Run::DropNoBasket,
    Run::CompassBias,
    Run::NoPlanner,
    Run::StartInZone,
    Run::FlagFenced,
    Run::TinyBudget,
];

/// The run that makes `event` fire (others may fire it too).
fn fires_in(event: Event) -> Run {
    match event {
        Event::RunStarted
        | Event::RunEnded
        | Event::BehaviorChanged
        | Event::MissionEnded
        | Event::CansatAcquired
        | Event::MissionOutcome => Run::LongGame,
        Event::EstopLatched | Event::EstopCleared => Run::Estop,
        Event::DeviceLost | Event::CansatGivenUp => Run::ArmDead,
        Event::CansatLost => Run::DropNoBasket,
        Event::HeadingSource | Event::StartBearingDisagrees => Run::CompassBias,
        Event::FenceBreachAhead => Run::NoPlanner,
        Event::FenceInside => Run::StartInZone,
        Event::FlagUnreachable => Run::FlagFenced,
        Event::NoPath | Event::PathFound => Run::TinyBudget,
    }
}

/// An event's fields: those every record of it carries, and those only
/// some do (at least one record of the run must). Together they are what
/// docs/api.md lists.
fn fields(event: Event) -> (&'static [&'static str], &'static [&'static str]) {
    match event {
        Event::RunStarted => (&["run_id", "seed", "label", "config"], &[]),
        Event::BehaviorChanged => (&["to", "holding"], &["from"]),
        Event::CansatAcquired => (&["reason", "t"], &[]),
        Event::EstopLatched | Event::EstopCleared | Event::PathFound | Event::FlagUnreachable => {
            (&[], &[])
        }
        Event::NoPath => (&["planner", "behavior"], &[]),
        Event::CansatGivenUp => (&["reason", "t"], &[]),
        Event::DeviceLost => (&["device", "t"], &[]),
        Event::CansatLost => (&["distance_m"], &[]),
        Event::HeadingSource => (&["source", "offset_deg", "t"], &["why"]),
        Event::StartBearingDisagrees => (&["by_deg", "hold_s", "t"], &[]),
        Event::FenceBreachAhead | Event::FenceInside => (&["x", "y"], &[]),
        Event::MissionEnded => (&["outcome", "reason", "t"], &[]),
        Event::MissionOutcome => (&["outcome", "reason"], &[]),
        Event::RunEnded => (
            &[
                "outcome",
                "reason",
                "mission_time_s",
                "distance_travelled_m",
                "cansat_in_basket",
                "pickup_attempts",
                "ticks",
                "tick_overruns",
            ],
            &["stop_distance_to_flag_m"],
        ),
    }
}

/// What a user checks of the event beyond its fields, against the run's
/// summary. None: as expected.
fn check(event: Event, records: &[&Value], s: &Summary) -> Option<String> {
    let first = records[0];
    let all = |f: &dyn Fn(&Value) -> bool| records.iter().all(|r| f(r));
    let bad = match event {
        Event::RunStarted => first["run_id"] != s.run_id.as_str() || first["seed"] != s.seed,
        Event::RunEnded => {
            first["outcome"] != s.outcome.name()
                || first["reason"] != s.reason.name()
                || first["ticks"] != s.ticks
        }
        Event::MissionEnded | Event::MissionOutcome => {
            first["outcome"] != s.outcome.name() || first["reason"] != s.reason.name()
        }
        Event::BehaviorChanged => {
            !all(&|r| r["to"].as_u64().is_some_and(|b| (1..=3).contains(&b)))
                || records.len() < s.phases.len()
        }
        Event::CansatAcquired => !s.cansat_acquired || !first["t"].is_number(),
        Event::EstopLatched | Event::EstopCleared => s.outcome != Outcome::Aborted,
        Event::DeviceLost => first["device"] != "arm",
        Event::CansatGivenUp => first["reason"] != Reason::ArmLost.name(),
        // Farther than `controller.aboard_radius_m` (configs/all.toml keeps its default, 15 m).
        Event::CansatLost => !first["distance_m"].as_f64().is_some_and(|d| d > 15.0),
        Event::HeadingSource => {
            first["source"] != "gps_course" || !all(&|r| r["offset_deg"].is_number())
        }
        // The scenario's compass reads 90 degrees clockwise of the truth.
        Event::StartBearingDisagrees => !first["by_deg"]
            .as_f64()
            .is_some_and(|d| (d - 90.0).abs() < 10.0),
        Event::FenceBreachAhead => !all(&|r| r["x"].is_number() && r["y"].is_number()),
        // Started inside: the summary says the rover was in a no-go cell.
        Event::FenceInside => {
            !s.entered_no_go || !all(&|r| r["x"].is_number() && r["y"].is_number())
        }
        Event::FlagUnreachable => s.reason != Reason::FlagUnreachable,
        Event::NoPath => !all(&|r| r["planner"] == "budget_exhausted" && r["behavior"].is_u64()),
        Event::PathFound => s.outcome != Outcome::Success,
    };
    bad.then(|| format!("not as expected: {}", first))
}

/// white_lake.toml with `edits` made to its text (each must be found).
fn white_lake_with(edits: &[(&str, &str)]) -> Scenario {
    let path = repo("scenarios/white_lake.toml");
    let mut text = std::fs::read_to_string(&path).expect("white_lake.toml");
    for (from, to) in edits {
        assert!(
            text.contains(from),
            "white_lake.toml no longer has {from:?}"
        );
        text = text.replace(from, to);
    }
    Scenario::from_toml(&text, &path.display().to_string()).expect("the edited scenario is valid")
}

/// The operator of `Run::Estop`.
#[derive(Debug, Default)]
struct Operator {
    ticks: u64,
}

impl MissionHooks for Operator {
    fn commands(&mut self) -> Vec<MissionCommand> {
        self.ticks += 1;
        match self.ticks {
            40 => vec![MissionCommand::Estop],
            80 => vec![MissionCommand::EstopClear],
            120 => vec![MissionCommand::Abort],
            _ => Vec::new(),
        }
    }
}

/// The run's scenario, configuration and seed, and its operator.
fn mission(run: Run) -> (Scenario, RoverConfig, u64, Box<dyn MissionHooks>) {
    let quiet: Box<dyn MissionHooks> = Box::new(Headless);
    match run {
        Run::LongGame => (scenario("white_lake"), config("gps_cmps_beacon"), 2, quiet),
        Run::Estop => (
            scenario("white_lake"),
            config("gps_cmps_beacon"),
            1,
            Box::new(Operator::default()),
        ),
        Run::ArmDead => (scenario("failure_arm_dead"), config("all"), 1, quiet),
        Run::DropNoBasket => {
            let mut c = config("all");
            c.devices.remove(&DeviceKind::Basket);
            (scenario("failure_drop_no_basket"), c, 1, quiet)
        }
        Run::CompassBias => (
            scenario("failure_compass_bias_surveyed"),
            config("all"),
            1,
            quiet,
        ),
        Run::NoPlanner => {
            let mut c = config("all");
            c.tasks.astar = false;
            (scenario("white_lake"), c, 1, quiet)
        }
        Run::StartInZone => (
            // The middle of the no-go line; a short mission, the point is
            // its start.
            white_lake_with(&[
                (
                    "[start]\nlat = 39.7905\nlon = -119.9730",
                    "[start]\nlat = 39.7940\nlon = -119.9695",
                ),
                ("time_limit_s = 3600", "time_limit_s = 300"),
            ]),
            config("gps_cmps_beacon"),
            1,
            quiet,
        ),
        Run::FlagFenced => (
            white_lake_with(&[
                (
                    "map = \"../maps/white_lake.json\"",
                    "map = \"../tests/data/events/flag_fenced.json\"",
                ),
                (
                    "[flag]\nlat = 39.79055\nlon = -119.97285",
                    "[flag]\nlat = 39.7860\nlon = -119.9730",
                ),
            ]),
            config("gps_cmps_beacon"),
            1,
            quiet,
        ),
        Run::TinyBudget => {
            let mut c = config("gps_cmps_beacon");
            c.astar_search_map.budget_nodes = 1;
            c.astar_search_map.retry_budget_factor = 100_000;
            (scenario("white_lake"), c, 1, quiet)
        }
    }
}

/// Runs `run` and says what is wrong with the events it should fire.
fn events_of(run: Run, runs: &TempRuns) -> Vec<String> {
    let (scenario, config, seed, mut hooks) = mission(run);
    let opts = RunOptions {
        seed: Some(seed),
        runs_dir: runs.0.clone(),
        ..RunOptions::default()
    };
    let label = format!("{run:?} ({} seed {seed})", scenario.name);
    let s = match run_sim_with(&scenario, &config, &opts, hooks.as_mut()) {
        Ok(s) => s,
        Err(e) => return vec![format!("{label}: the run failed to start: {e}")],
    };
    let log = runs.0.join(&s.run_id).join("log.jsonl");
    let text = std::fs::read_to_string(&log).unwrap_or_else(|e| panic!("{label}: {log:?}: {e}"));
    let records: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{label}: bad line {l:?}: {e}")))
        .collect();
    let mut wrong = Vec::new();
    for event in Event::ALL.into_iter().filter(|e| fires_in(*e) == run) {
        let name = event.name();
        let of: Vec<&Value> = records.iter().filter(|r| r["event"] == name).collect();
        let why =
            |what: String| format!("{label}: {name}: {what} ({:?} {:?})", s.outcome, s.reason);
        if of.is_empty() {
            wrong.push(why("never fired".into()));
            continue;
        }
        let (always, sometimes) = fields(event);
        for field in always {
            if let Some(r) = of.iter().find(|r| r.get(field).is_none_or(Value::is_null)) {
                wrong.push(why(format!("a record without {field}: {r}")));
            }
        }
        for field in sometimes {
            if !of
                .iter()
                .any(|r| r.get(field).is_some_and(|v| !v.is_null()))
            {
                wrong.push(why(format!("no record has {field}")));
            }
        }
        wrong.extend(check(event, &of, &s).map(why));
    }
    wrong
}

#[test]
fn every_event_fires_with_its_documented_fields() {
    let runs = TempRuns::new("events");
    let failures = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for chunk in RUNS.chunks(RUNS.len().div_ceil(2)) {
            let (runs, failures) = (&runs, &failures);
            scope.spawn(move || {
                for &run in chunk {
                    let wrong = events_of(run, runs);
                    failures.lock().expect("lock").extend(wrong);
                }
            });
        }
    });
    let failures = failures.into_inner().expect("lock");
    assert!(
        failures.is_empty(),
        "events not as expected:\n{}",
        failures.join("\n")
    );
    // Every run is some event's.
    for run in RUNS {
        assert!(
            Event::ALL.iter().any(|e| fires_in(*e) == run),
            "{run:?} fires no event of its own"
        );
    }
}

/// docs/api.md's table of events: each row's name and the backquoted
/// field names of its last column.
fn documented_events() -> Vec<(String, BTreeSet<String>)> {
    let text = std::fs::read_to_string(repo("docs/api.md")).expect("docs/api.md");
    let section = text
        .split("### Events")
        .nth(1)
        .expect("docs/api.md has an Events section");
    let backquoted =
        |s: &str| -> Vec<String> { s.split('`').skip(1).step_by(2).map(String::from).collect() };
    section
        .lines()
        .skip_while(|l| !l.starts_with("| `event`"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|row| {
            let cells: Vec<&str> = row.split('|').collect();
            let name = backquoted(cells[1]).concat();
            let fields = backquoted(cells[cells.len() - 2]).into_iter().collect();
            (name, fields)
        })
        .collect()
}

#[test]
fn docs_list_every_event_with_the_fields_it_carries() {
    let documented = documented_events();
    let names: BTreeSet<&str> = documented.iter().map(|(n, _)| n.as_str()).collect();
    let events: BTreeSet<&str> = Event::ALL.iter().map(|e| e.name()).collect();
    assert_eq!(
        names, events,
        "docs/api.md's events table vs rover::event::Event"
    );
    assert_eq!(documented.len(), Event::ALL.len(), "an event listed twice");
    for (name, listed) in &documented {
        let event = Event::from_name(name).expect("named above");
        let (always, sometimes) = fields(event);
        let checked: BTreeSet<String> = always
            .iter()
            .chain(sometimes)
            .map(|f| f.to_string())
            .collect();
        assert_eq!(
            listed, &checked,
            "{name}: the fields docs/api.md lists vs those the test checks"
        );
    }
}
