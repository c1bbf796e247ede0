//! The campaign's statistics: one record per run in, the report's figures
//! out (success rate with its Wilson 95% interval, the share of runs that
//! ended as expected, outcomes and reasons counted, stop distances'
//! median/p90/max, no-go entries). Pure functions of the records, so the
//! report can be checked on a hand-made set.

use serde::Serialize;
use std::collections::BTreeMap;

/// One run as the report needs it (a subset of the per-run JSON line).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunRecord {
    pub seed: u64,
    /// The thesis failure injected (`none` without `--faults thesis`).
    pub fault: String,
    /// What was injected, in words (times, sizes).
    pub fault_detail: String,
    /// The outcome the run should end with: `success`, or
    /// `returned_without_cansat` when the fault makes success impossible.
    pub expected: String,
    /// The reason a run that cannot succeed must give (`camera_lost`,
    /// `arm_lost`, `cansat_unreachable`); a run is as expected only with it.
    pub expected_reason: Option<String>,
    pub success_possible: bool,
    /// The summary's outcome and reason, read generically (a string, or an
    /// enum with a reason).
    pub outcome: String,
    pub reason: Option<String>,
    pub as_expected: bool,
    pub stop_distance_to_flag_m: Option<f64>,
    pub entered_no_go: bool,
    pub mission_time_s: f64,
    pub distance_travelled_m: f64,
    pub pickup_attempts: u64,
    pub cansat_in_basket: bool,
    pub wall_time_s: f64,
    /// The command that runs exactly this mission again.
    pub reproduce: String,
}

impl RunRecord {
    pub fn success(&self) -> bool {
        self.outcome == "success"
    }
}

/// A share with its Wilson score interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rate {
    pub k: usize,
    pub n: usize,
    /// k / n (0 when n is 0).
    pub rate: f64,
    /// 95% Wilson interval [low, high].
    pub ci95: [f64; 2],
}

impl Rate {
    pub fn new(k: usize, n: usize) -> Rate {
        Rate {
            k,
            n,
            rate: if n == 0 { 0.0 } else { k as f64 / n as f64 },
            ci95: wilson(k, n, 1.959_963_984_540_054),
        }
    }
}

/// Wilson score interval for k successes in n trials at normal quantile z.
/// No runs say nothing: [0, 1].
pub fn wilson(k: usize, n: usize, z: f64) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let n_f = n as f64;
    let p = k as f64 / n_f;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n_f)) / (1.0 + z2 / n_f);
    let half = z / (1.0 + z2 / n_f) * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt();
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

/// The q-quantile (0..=1) by linear interpolation between order statistics
/// (the usual "type 7"); none of an empty set.
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let h = (sorted.len() - 1) as f64 * q.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Distances {
    /// Runs that have a stop distance.
    pub n: usize,
    pub median_m: Option<f64>,
    pub p90_m: Option<f64>,
    pub max_m: Option<f64>,
}

/// Per injected fault: how its runs went.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultTally {
    pub runs: usize,
    pub success: usize,
    pub as_expected: usize,
}

/// The campaign's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stats {
    pub runs: usize,
    /// Success among all runs.
    pub success_all: Rate,
    /// Success among the runs whose fault leaves success possible: the
    /// figure the goal is about.
    pub success_possible: Rate,
    /// Runs that ended the way their fault says they should.
    pub as_expected: Rate,
    pub outcomes: BTreeMap<String, usize>,
    /// `outcome/reason` pairs.
    pub reasons: BTreeMap<String, usize>,
    pub faults: BTreeMap<String, FaultTally>,
    pub stop_distance: Distances,
    /// Runs whose true path touched a blocked cell.
    pub no_go_entries: usize,
}

pub fn stats(runs: &[RunRecord]) -> Stats {
    let count = |f: &dyn Fn(&RunRecord) -> bool| runs.iter().filter(|r| f(r)).count();
    let possible = count(&|r| r.success_possible);
    let mut outcomes = BTreeMap::new();
    let mut reasons = BTreeMap::new();
    let mut faults: BTreeMap<String, FaultTally> = BTreeMap::new();
    for r in runs {
        *outcomes.entry(r.outcome.clone()).or_insert(0) += 1;
        let key = format!("{}/{}", r.outcome, r.reason.as_deref().unwrap_or("-"));
        *reasons.entry(key).or_insert(0) += 1;
        let t = faults.entry(r.fault.clone()).or_insert(FaultTally {
            runs: 0,
            success: 0,
            as_expected: 0,
        });
        t.runs += 1;
        t.success += usize::from(r.success());
        t.as_expected += usize::from(r.as_expected);
    }
    let mut d: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.stop_distance_to_flag_m)
        .filter(|d| d.is_finite())
        .collect();
    d.sort_by(f64::total_cmp);
    Stats {
        runs: runs.len(),
        success_all: Rate::new(count(&|r| r.success()), runs.len()),
        success_possible: Rate::new(count(&|r| r.success_possible && r.success()), possible),
        as_expected: Rate::new(count(&|r| r.as_expected), runs.len()),
        outcomes,
        reasons,
        faults,
        stop_distance: Distances {
            n: d.len(),
            median_m: quantile(&d, 0.5),
            p90_m: quantile(&d, 0.9),
            max_m: d.last().copied(),
        },
        no_go_entries: count(&|r| r.entered_no_go),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(seed: u64, outcome: &str, possible: bool, stop: Option<f64>, no_go: bool) -> RunRecord {
        let expected = if possible {
            "success"
        } else {
            "returned_without_cansat"
        };
        RunRecord {
            seed,
            fault: if possible { "none" } else { "camera_loss" }.into(),
            fault_detail: String::new(),
            expected: expected.into(),
            expected_reason: None,
            success_possible: possible,
            outcome: outcome.into(),
            reason: (outcome != "success").then(|| "timeout".into()),
            as_expected: outcome == expected,
            stop_distance_to_flag_m: stop,
            entered_no_go: no_go,
            mission_time_s: 1000.0,
            distance_travelled_m: 2000.0,
            pickup_attempts: 1,
            cansat_in_basket: outcome == "success",
            wall_time_s: 1.0,
            reproduce: String::new(),
        }
    }

    #[test]
    fn wilson_matches_published_values() {
        // Reference values of the Wilson score interval at 95%.
        let close =
            |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-4 && (a[1] - b[1]).abs() < 1e-4;
        let z = 1.959_963_984_540_054;
        assert!(
            close(wilson(5, 10, z), [0.2366, 0.7634]),
            "{:?}",
            wilson(5, 10, z)
        );
        assert!(
            close(wilson(0, 10, z), [0.0, 0.2775]),
            "{:?}",
            wilson(0, 10, z)
        );
        assert!(
            close(wilson(10, 10, z), [0.7225, 1.0]),
            "{:?}",
            wilson(10, 10, z)
        );
        assert!(
            close(wilson(196, 200, z), [0.9497, 0.9922]),
            "{:?}",
            wilson(196, 200, z)
        );
        assert_eq!(wilson(0, 0, z), [0.0, 1.0]);
    }

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let d = [1.0, 2.0, 3.0, 4.0, 10.0];
        assert_eq!(quantile(&d, 0.5), Some(3.0));
        assert!((quantile(&d, 0.9).expect("some") - 7.6).abs() < 1e-12);
        assert_eq!(quantile(&d, 1.0), Some(10.0));
        assert_eq!(quantile(&[], 0.5), None);
        assert_eq!(quantile(&[2.5], 0.9), Some(2.5));
    }

    #[test]
    fn a_hand_made_campaign_adds_up() {
        let runs = vec![
            run(1, "success", true, Some(1.0), false),
            run(2, "success", true, Some(2.0), false),
            run(3, "stranded", true, None, true),
            run(4, "returned_without_cansat", false, Some(4.0), false),
            run(5, "failure", false, Some(900.0), false),
        ];
        let s = stats(&runs);
        assert_eq!(s.runs, 5);
        assert_eq!((s.success_all.k, s.success_all.n), (2, 5));
        assert_eq!((s.success_possible.k, s.success_possible.n), (2, 3));
        assert!((s.success_possible.rate - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!((s.as_expected.k, s.as_expected.n), (3, 5));
        assert_eq!(s.outcomes["success"], 2);
        assert_eq!(s.outcomes["failure"], 1);
        assert_eq!(s.reasons["stranded/timeout"], 1);
        assert_eq!(s.reasons["success/-"], 2);
        assert_eq!(s.faults["camera_loss"].runs, 2);
        assert_eq!(s.faults["camera_loss"].as_expected, 1);
        assert_eq!(s.no_go_entries, 1);
        assert_eq!(s.stop_distance.n, 4);
        assert_eq!(s.stop_distance.median_m, Some(3.0));
        assert_eq!(s.stop_distance.max_m, Some(900.0));
        // p90 of [1, 2, 4, 900]: 0.7 of the way from 4 to 900.
        assert!((s.stop_distance.p90_m.expect("p90") - (4.0 + 0.7 * 896.0)).abs() < 1e-9);
        let lo_hi = s.success_possible.ci95;
        assert!(lo_hi[0] < 2.0 / 3.0 && lo_hi[1] > 2.0 / 3.0);
    }
}
