//! Preconditions (thesis 3.2.4): the facts, computed from behaviour outputs
//! each tick, that decide which abstract behaviour runs. Sequencing comes
//! from these alone, never from a hard-coded order. `compute` is a pure
//! function of what the tick observed and believes; the beliefs themselves
//! are updated in `beliefs.rs` before it runs.

use super::abstract_behaviors;
use super::config::ControllerParams;
use super::self_config::Tasks;
use serde::Serialize;

/// What the preconditions are computed from, this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observed {
    /// The belief that the CanSat is aboard.
    pub cansat_acquired: bool,
    /// waypoint_tracker's data state is GOOD.
    pub beacon_good: bool,
    /// From the estimated position to the CanSat estimate, metres.
    pub to_cansat_m: Option<f64>,
    /// From the estimated position to the flag, metres.
    pub to_flag_m: Option<f64>,
    /// Since when the estimate has stayed near the flag (within `at_flag_m`
    /// when it came, within `flag_settle_radius_m` since).
    pub at_flag_since: Option<f64>,
    /// This tick's time, s.
    pub now: f64,
    /// The CanSat was given up.
    pub abandoned: bool,
}

/// The preconditions of this tick. `previous` is last tick's, for the
/// hysteresis of `near_cansat`.
pub fn compute(
    observed: &Observed,
    previous: &Preconditions,
    params: &ControllerParams,
    tasks: &Tasks,
) -> Preconditions {
    let mut pre = Preconditions {
        cansat_acquired: observed.cansat_acquired,
        beacon_good: observed.beacon_good,
        // Hysteresis: once near, the rover stays "near" a little farther
        // out, so behaviours 1 and 2 do not flicker at the boundary.
        near_cansat: observed.to_cansat_m.is_some_and(|d| {
            let range = params.short_game_range_m;
            d <= if previous.near_cansat {
                range * 1.4
            } else {
                range
            }
        }),
        at_cansat: at_cansat(observed.to_cansat_m, params),
        // Came within the circle and settled there (the re-check of the flag).
        at_flag: observed
            .at_flag_since
            .is_some_and(|t| observed.now - t >= params.flag_settle_s),
        abandoned: observed.abandoned,
        finished: false,
    };
    pre.finished = abstract_behaviors::finished(&pre, tasks);
    pre
}

/// Within acquisition range of the CanSat estimate (also the dwell rule's
/// trigger in `beliefs.rs`).
pub fn at_cansat(to_cansat_m: Option<f64>, params: &ControllerParams) -> bool {
    to_cansat_m.is_some_and(|d| d <= params.acquire_radius_m)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Preconditions {
    /// The controller believes it holds the CanSat.
    pub cansat_acquired: bool,
    /// waypoint_tracker's data state is GOOD.
    pub beacon_good: bool,
    /// The CanSat estimate is within short-game range.
    pub near_cansat: bool,
    /// The CanSat estimate is within acquisition range.
    pub at_cansat: bool,
    /// The flag is within its arrival distance.
    pub at_flag: bool,
    /// The CanSat was given up (unreachable, pickup failed, a device lost,
    /// the time budget): the rover goes home without it.
    pub abandoned: bool,
    /// The mission's task is complete.
    pub finished: bool,
}

impl Preconditions {
    /// The names of those that hold, comma-separated (for the log).
    pub fn holding(&self) -> String {
        self.named()
            .into_iter()
            .filter(|(_, holds)| *holds)
            .map(|(name, _)| name)
            .collect::<Vec<_>>()
            .join(",")
    }

    /// Name -> value, in a fixed order, for telemetry.
    pub fn named(&self) -> [(&'static str, bool); 7] {
        [
            ("cansat_acquired", self.cansat_acquired),
            ("beacon_good", self.beacon_good),
            ("near_cansat", self.near_cansat),
            ("at_cansat", self.at_cansat),
            ("at_flag", self.at_flag),
            ("abandoned", self.abandoned),
            ("finished", self.finished),
        ]
    }
}
