//! The Monte Carlo campaign behind `comeback campaign`: many seeded
//! missions run in parallel, each drawing its world (wind, sun, noise,
//! the field profile's realism) and, with `--faults thesis`, one of the
//! 2007 failures from its seed; one record per run, then the statistics
//! (`stats`) and the report files (`report`).
//!
//! Runs are independent: each worker thread builds its own world and
//! controller from the shared scenario and config, so the run of seed N
//! is the same whatever the number of jobs or the order they finish in.
//! Records come back in seed order.

pub mod report;
pub mod stats;
pub mod thesis;

use rover::controller::config::RoverConfig;
use rover::geo::{Point, UtmZone};
use rover::mission::{self, MissionHooks, RunOptions, Summary};
use rover::planner::Map;
use rover::sim::{field, Scenario};
use serde_json::Value;
use stats::RunRecord;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use thesis::Injected;

/// Which failures a campaign injects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FaultSet {
    /// Only what the scenario itself has.
    None,
    /// One of the thesis's failures per run (`thesis::KINDS`).
    Thesis,
}

impl FaultSet {
    pub fn name(self) -> &'static str {
        match self {
            FaultSet::None => "none",
            FaultSet::Thesis => "thesis",
        }
    }
}

/// Everything a campaign needs, already loaded.
#[derive(Debug, Clone)]
pub struct Campaign {
    pub profile: String,
    pub scenario: Scenario,
    /// The scenario and config as named on the command line (for the
    /// reproduce commands).
    pub scenario_arg: Option<String>,
    pub config_arg: Option<String>,
    pub config: RoverConfig,
    pub map: Option<Arc<Map>>,
    pub zone: UtmZone,
    pub faults: FaultSet,
    pub runs: usize,
    pub jobs: usize,
    pub seed_base: u64,
    pub runs_dir: PathBuf,
    pub log_level: tracing::Level,
}

/// One finished run: its record and what the report draws.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub record: RunRecord,
    pub run_id: String,
    /// The rover's true path, mission frame.
    pub track: Vec<Point>,
    /// The scenario this seed ran in (draws made, fault written in).
    pub scenario: Scenario,
}

impl Campaign {
    /// The zone of the map, or of the start without one.
    pub fn new_zone(scenario: &Scenario, map: Option<&Map>) -> Result<UtmZone, String> {
        match map {
            Some(m) => Ok(m.zone),
            None => {
                UtmZone::of(scenario.start_lat_lon()).map_err(|e| format!("scenario start: {e}"))
            }
        }
    }

    pub fn seeds(&self) -> impl Iterator<Item = u64> + '_ {
        (0..self.runs as u64).map(|i| self.seed_base.wrapping_add(i))
    }

    /// The scenario seed `seed` runs in, and what was injected.
    pub fn scenario_for(&self, seed: u64) -> (Scenario, Injected) {
        let mut s = field::drawn_for_seed(&self.scenario, seed, self.zone);
        // The run is given its seed anyway; the scenario says it too, so a
        // failing run's written-out world reproduces it on its own.
        s.seed = seed;
        let injected = match self.faults {
            FaultSet::None => Injected::none(),
            FaultSet::Thesis => thesis::inject(&mut s, seed, self.map.as_deref(), self.zone),
        };
        (s, injected)
    }

    /// The command that runs exactly seed `seed` of this campaign again.
    pub fn reproduce(&self, seed: u64) -> String {
        let mut cmd = format!(
            "comeback campaign --profile {} --faults {} --runs 1 --seed-base {seed}",
            self.profile,
            self.faults.name()
        );
        if let Some(s) = &self.scenario_arg {
            cmd.push_str(&format!(" --scenario {s}"));
        }
        if let Some(c) = &self.config_arg {
            cmd.push_str(&format!(" --config {c}"));
        }
        cmd
    }

    /// Runs one seed to its end.
    pub fn run_one(&self, seed: u64) -> Result<RunResult, String> {
        let (scenario, injected) = self.scenario_for(seed);
        let opts = RunOptions {
            seed: Some(seed),
            runs_dir: self.runs_dir.clone(),
            log_level: self.log_level,
            pace: None,
            wait_for_start: false,
            stepper: None,
            // No run.mcap per campaign run: it would cost every tick a
            // telemetry snapshot, and each run is reproduced from its seed.
            record: rover::record::RecordOptions {
                enabled: false,
                ..Default::default()
            },
        };
        let mut hooks = Track::default();
        let summary = mission::run_sim_with(&scenario, &self.config, &opts, &mut hooks)
            .map_err(|e| format!("seed {seed}: {e}"))?;
        let record = record_of(&summary, seed, &injected, self.reproduce(seed))?;
        Ok(RunResult {
            record,
            run_id: summary.run_id.clone(),
            track: hooks.path,
            scenario,
        })
    }

    /// Runs every seed on `jobs` threads; `each` sees the results in seed
    /// order as they become available (for printing as the campaign goes).
    pub fn run(&self, mut each: impl FnMut(&RunResult)) -> Result<Vec<RunResult>, String> {
        let seeds: Vec<u64> = self.seeds().collect();
        let next = AtomicUsize::new(0);
        let (tx, rx) = std::sync::mpsc::channel::<(usize, Result<RunResult, String>)>();
        let jobs = self.jobs.clamp(1, seeds.len().max(1));
        std::thread::scope(|scope| {
            for _ in 0..jobs {
                let tx = tx.clone();
                let (next, seeds) = (&next, &seeds);
                scope.spawn(move || loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&seed) = seeds.get(i) else { break };
                    if tx.send((i, self.run_one(seed))).is_err() {
                        break;
                    }
                });
            }
            drop(tx);
            let mut pending = BTreeMap::new();
            let mut done = Vec::with_capacity(seeds.len());
            let mut first_error = None;
            for (i, result) in rx {
                pending.insert(i, result);
                while let Some(r) = pending.remove(&done.len()) {
                    match r {
                        Ok(run) => {
                            each(&run);
                            done.push(Some(run));
                        }
                        Err(e) => {
                            first_error.get_or_insert(e);
                            done.push(None);
                        }
                    }
                }
            }
            match first_error {
                Some(e) => Err(e),
                None => Ok(done.into_iter().flatten().collect()),
            }
        })
    }
}

/// Collects the true path at the end of a simulated run.
#[derive(Debug, Default)]
struct Track {
    path: Vec<Point>,
}

impl MissionHooks for Track {
    fn sim_track(&mut self, path: &[Point]) {
        self.path = path.to_vec();
    }
}

/// The summary's outcome and reason, whatever their shape: a plain string
/// (`"success"`), an object with a kind (`{"kind": .., "reason": ..}`) or an
/// externally tagged enum (`{"returned_without_cansat": {"reason": ..}}`);
/// the reason from the summary's `reason`, or from inside the outcome.
pub fn outcome_of(summary: &Value) -> (String, Option<String>) {
    let text = |v: &Value| match v {
        Value::String(s) => Some(s.clone()),
        Value::Null => None,
        Value::Object(o) => o
            .get("kind")
            .or_else(|| o.get("code"))
            .and_then(|k| k.as_str().map(String::from))
            .or_else(|| o.keys().next().cloned()),
        other => Some(other.to_string()),
    };
    let outcome_v = summary.get("outcome").cloned().unwrap_or(Value::Null);
    let outcome = match &outcome_v {
        Value::Object(o) => o
            .get("kind")
            .or_else(|| o.get("outcome"))
            .or_else(|| o.get("type"))
            .and_then(|k| k.as_str().map(String::from))
            .or_else(|| (o.len() == 1).then(|| o.keys().next().cloned()).flatten()),
        v => text(v),
    }
    .unwrap_or_else(|| "unknown".into());
    let inner_reason = match &outcome_v {
        Value::Object(o) => o.get("reason").cloned().or_else(|| {
            (o.len() == 1)
                .then(|| o.values().next().and_then(|v| v.get("reason")).cloned())
                .flatten()
        }),
        _ => None,
    };
    let reason = inner_reason
        .as_ref()
        .and_then(text)
        .or_else(|| summary.get("reason").and_then(text));
    (outcome, reason)
}

fn record_of(
    summary: &Summary,
    seed: u64,
    injected: &Injected,
    reproduce: String,
) -> Result<RunRecord, String> {
    let v = serde_json::to_value(summary).map_err(|e| format!("seed {seed}: summary: {e}"))?;
    let (outcome, reason) = outcome_of(&v);
    let num = |k: &str| v.get(k).and_then(Value::as_f64);
    let expected = injected.expected().to_string();
    let expected_reason = injected.expected_reason();
    let reason_fits = expected_reason.is_none_or(|want| reason.as_deref() == Some(want));
    Ok(RunRecord {
        seed,
        fault: injected.kind.to_string(),
        fault_detail: injected.detail.clone(),
        as_expected: outcome == expected && reason_fits,
        expected,
        expected_reason: expected_reason.map(str::to_string),
        success_possible: injected.success_possible,
        outcome,
        reason,
        stop_distance_to_flag_m: num("stop_distance_to_flag_m"),
        entered_no_go: v
            .get("entered_no_go")
            .and_then(Value::as_bool)
            .unwrap_or(false),
        mission_time_s: num("mission_time_s").unwrap_or(0.0),
        distance_travelled_m: num("distance_travelled_m").unwrap_or(0.0),
        pickup_attempts: v
            .get("pickup_attempts")
            .and_then(Value::as_u64)
            .unwrap_or(0),
        cansat_in_basket: v
            .get("cansat_in_basket")
            .and_then(Value::as_bool)
            .unwrap_or(false),
        wall_time_s: num("wall_time_s").unwrap_or(0.0),
        reproduce,
    })
}

/// Writes a scenario as TOML that loads back into the same scenario (the
/// map path made absolute, so the file works from anywhere).
pub fn scenario_toml(s: &Scenario) -> Result<String, String> {
    let mut s = s.clone();
    if let Some(map) = &s.map {
        s.map = Some(std::fs::canonicalize(map).unwrap_or_else(|_| map.clone()));
    }
    toml::to_string(&s).map_err(|e| format!("scenario {}: {e}", s.name))
}

/// Creates `dir` and names it in the error.
pub fn ensure_dir(dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn outcomes_are_read_whatever_their_shape() {
        let plain = json!({"outcome": "failure", "reason": "timeout"});
        assert_eq!(
            outcome_of(&plain),
            ("failure".into(), Some("timeout".into()))
        );
        let tagged = json!({"outcome": {"returned_without_cansat": {"reason": "camera_lost"}}, "reason": "completed"});
        assert_eq!(
            outcome_of(&tagged),
            ("returned_without_cansat".into(), Some("camera_lost".into()))
        );
        let kind = json!({"outcome": {"kind": "stranded", "reason": "drive_lost"}});
        assert_eq!(
            outcome_of(&kind),
            ("stranded".into(), Some("drive_lost".into()))
        );
        let split =
            json!({"outcome": "returned_without_cansat", "reason": {"kind": "time_budget"}});
        assert_eq!(
            outcome_of(&split),
            ("returned_without_cansat".into(), Some("time_budget".into()))
        );
        let success = json!({"outcome": "success", "reason": null});
        assert_eq!(outcome_of(&success), ("success".into(), None));
        assert_eq!(outcome_of(&json!({})).0, "unknown");
    }

    fn field_campaign(faults: FaultSet) -> Campaign {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let (scenario, config) = mission::load_inputs(
            &root.join("scenarios/white_lake_field.toml"),
            &root.join("configs/all.toml"),
        )
        .expect("inputs load");
        let map = mission::load_scenario_map(&scenario).expect("map loads");
        let zone = Campaign::new_zone(&scenario, map.as_deref()).expect("zone");
        Campaign {
            profile: "field".into(),
            scenario,
            scenario_arg: None,
            config_arg: None,
            config,
            map,
            zone,
            faults,
            runs: 1,
            jobs: 1,
            seed_base: 1,
            runs_dir: std::env::temp_dir(),
            log_level: tracing::Level::WARN,
        }
    }

    /// Field campaign seeds that once failed, each for a reason of its own
    /// that the short game now handles.
    #[test]
    fn field_failures_once_found_now_succeed() {
        let mut c = field_campaign(FaultSet::Thesis);
        c.runs_dir =
            std::env::temp_dir().join(format!("comeback-fixed-seeds-{}", std::process::id()));
        let cases = [
            // The canopy placed from 37 m (a blob at the frame's side has
            // no range, and the place read before it was kept): three
            // stand-off points 8 m beyond the canopy, facing nothing.
            (189, "a canopy placed from afar"),
            // The compass distrusted mid-sweep: every further line turned
            // 26 deg off the wind with it, 68 grabs beside the can.
            (56, "lines planned with a distrusted compass"),
            // The canopy 51 deg off the wind seen in the descent: found
            // on a line beyond the fan of side steps.
            (14, "a canopy far off the wind"),
            // Fallen out after the pickup: picked up again with every
            // try, from the line that worked, not with the two left over.
            (16, "a CanSat picked up again after falling out"),
            // Fallen out after a pickup on the line 16 deg left of the
            // wind: the next lines are that one's neighbours, not the rest
            // of the fan (14 lines, 130 grabs, none on the line 8 deg left).
            (186, "the lines round the one that found the can"),
            // The basket switch stuck closed at 219 s: it confirmed a grab
            // 2.9 m short of the can. Now lost as a device; the camera
            // checks the pickups.
            (257, "a basket switch stuck closed"),
        ];
        let campaign = &c;
        let failures: Vec<String> = std::thread::scope(|scope| {
            let runs: Vec<_> = cases
                .iter()
                .map(|&(seed, why)| (seed, why, scope.spawn(move || campaign.run_one(seed))))
                .collect();
            runs.into_iter()
                .filter_map(|(seed, why, run)| {
                    let r = run.join().expect("run thread").expect("run");
                    let ok = r.record.success() && r.record.cansat_in_basket;
                    (!ok).then(|| {
                        format!(
                            "seed {seed} ({why}): {} {:?} after {} grabs; {}",
                            r.record.outcome,
                            r.record.reason,
                            r.record.pickup_attempts,
                            r.record.reproduce
                        )
                    })
                })
                .collect()
        });
        let _ = std::fs::remove_dir_all(&c.runs_dir);
        assert!(failures.is_empty(), "{failures:#?}");
    }

    #[test]
    fn a_runs_scenario_written_out_loads_back_the_same() {
        let c = field_campaign(FaultSet::Thesis);
        for seed in 1..=12 {
            let (mut s, injected) = c.scenario_for(seed);
            let text = scenario_toml(&s).expect("serialises");
            let back = Scenario::from_toml(&text, "/elsewhere/seed.toml").expect("loads back");
            assert_eq!(back.seed, seed, "the written-out world names its seed");
            s.map = s
                .map
                .as_ref()
                .map(|m| std::fs::canonicalize(m).expect("map exists"));
            assert_eq!(back, s, "seed {seed} ({})", injected.kind);
        }
    }

    #[test]
    fn thesis_faults_cover_every_kind_and_land_in_zones_when_asked() {
        let c = field_campaign(FaultSet::Thesis);
        let map = c.map.clone().expect("map");
        let mut seen = std::collections::BTreeSet::new();
        for seed in 1..=80 {
            let (s, injected) = c.scenario_for(seed);
            seen.insert(injected.kind);
            assert_eq!(
                c.scenario_for(seed).1,
                injected,
                "seed {seed} draws again the same"
            );
            match injected.kind {
                "camera_loss" | "arm_loss" | "cansat_in_zone" => {
                    assert!(!injected.success_possible);
                    assert_eq!(injected.expected(), "returned_without_cansat");
                    assert!(injected.expected_reason().is_some(), "{}", injected.kind);
                }
                _ => assert!(injected.success_possible, "{}", injected.kind),
            }
            if injected.kind == "cansat_in_zone" {
                // Where it lands with the mean wind, from its low drop.
                let r = c.zone.to_point(s.release_lat_lon()).expect("release");
                let fall = s.cansat.release_alt_agl_m / s.cansat.descent_mps;
                let toward = rover::geo::bearing_deg_to_heading(s.wind.from_deg + 180.0);
                let landing = r.offset(toward, s.wind.speed_mps * fall);
                let cell = map.cell_of(landing).expect("on the map");
                assert!(map.grid.is_blocked(cell), "seed {seed}: lands at {cell:?}");
            }
        }
        assert_eq!(seen.len(), thesis::KINDS.len(), "{seen:?}");
        let none = field_campaign(FaultSet::None);
        assert_eq!(none.scenario_for(3).1.kind, "none");
        assert!(none.scenario_for(3).0.faults.is_empty());
    }
}
