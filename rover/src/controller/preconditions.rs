//! Preconditions (thesis 3.2.4): the facts, computed from behaviour outputs
//! each tick, that decide which abstract behaviour runs. Sequencing comes
//! from these alone, never from a hard-coded order.

use serde::Serialize;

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
