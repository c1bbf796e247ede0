//! How a mission ended, in one vocabulary for the whole program: the run
//! summary, telemetry, the runs list and the console all show an `Outcome`
//! and its `Reason`, serialized once here (snake_case strings).
//!
//! - `success`: the task done (the CanSat in the basket at the flag, or
//!   the part of it this rover's devices allow);
//! - `returned_without_cansat`: the rover came home without it, and says why;
//! - `stranded`: the rover could not get home;
//! - `aborted` / `estop`: the operator ended the run.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Success,
    ReturnedWithoutCansat,
    Stranded,
    Aborted,
    Estop,
}

impl Outcome {
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Success => "success",
            Outcome::ReturnedWithoutCansat => "returned_without_cansat",
            Outcome::Stranded => "stranded",
            Outcome::Aborted => "aborted",
            Outcome::Estop => "estop",
        }
    }

    /// Whether the rover ended at the flag (its stop distance is the score).
    pub fn reached_home(self) -> bool {
        matches!(self, Outcome::Success | Outcome::ReturnedWithoutCansat)
    }
}

/// Why a mission ended the way it did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reason {
    /// The task was done.
    Completed,
    /// The camera was lost before the pickup: the rover stopped at the
    /// beacon's estimate, as a rover without a camera would, and went home.
    CameraLost,
    /// The arm was lost before the pickup.
    ArmLost,
    /// The CanSat lies where the rover may not go (a no-go zone, or no path).
    CansatUnreachable,
    /// The pickup failed as many times as allowed.
    PickupFailed,
    /// The time left was what the drive home needs.
    TimeBudget,
    /// The controller believed it held the CanSat, but it was not aboard
    /// (the simulator's truth; a real rover cannot tell).
    CansatNotAboard,
    /// No path home: the flag cannot be reached without crossing a zone.
    FlagUnreachable,
    /// A device the remaining task needs stayed gone.
    DeviceFailure,
    /// The run's time limit stopped it.
    TimeLimit,
    /// No abstract behaviour's preconditions held (a controller error).
    NoBehavior,
    /// The operator aborted.
    Operator,
    /// The emergency stop was latched when the run ended.
    Estop,
}

impl Reason {
    pub fn name(self) -> &'static str {
        match self {
            Reason::Completed => "completed",
            Reason::CameraLost => "camera_lost",
            Reason::ArmLost => "arm_lost",
            Reason::CansatUnreachable => "cansat_unreachable",
            Reason::PickupFailed => "pickup_failed",
            Reason::TimeBudget => "time_budget",
            Reason::CansatNotAboard => "cansat_not_aboard",
            Reason::FlagUnreachable => "flag_unreachable",
            Reason::DeviceFailure => "device_failure",
            Reason::TimeLimit => "time_limit",
            Reason::NoBehavior => "no_behavior",
            Reason::Operator => "operator",
            Reason::Estop => "estop",
        }
    }
}

/// An outcome with its reason, as telemetry and the summary carry it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Verdict {
    pub outcome: Outcome,
    pub reason: Reason,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({})", self.outcome.name(), self.reason.name())
    }
}

/// Why a mission ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    Completed,
    NoBehavior,
    Timeout,
    Estop,
    Aborted,
    DeviceFailure,
    /// The flag cannot be reached without crossing a no-go zone.
    FlagUnreachable,
}

impl EndReason {
    pub fn is_success(self) -> bool {
        self == EndReason::Completed
    }
}

/// The outcome of a mission that ended for `end`, by the controller's own
/// belief: `given_up` is why it gave the CanSat up, if it did.
pub fn verdict_of(end: EndReason, given_up: Option<Reason>) -> Verdict {
    let (outcome, reason) = match end {
        EndReason::Completed => match given_up {
            Some(r) => (Outcome::ReturnedWithoutCansat, r),
            None => (Outcome::Success, Reason::Completed),
        },
        EndReason::NoBehavior => (Outcome::Stranded, Reason::NoBehavior),
        EndReason::Timeout => (Outcome::Stranded, Reason::TimeLimit),
        EndReason::Estop => (Outcome::Estop, Reason::Estop),
        EndReason::Aborted => (Outcome::Aborted, Reason::Operator),
        EndReason::DeviceFailure => (Outcome::Stranded, Reason::DeviceFailure),
        EndReason::FlagUnreachable => (Outcome::Stranded, Reason::FlagUnreachable),
    };
    Verdict { outcome, reason }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_match_the_serialized_strings() {
        for o in [
            Outcome::Success,
            Outcome::ReturnedWithoutCansat,
            Outcome::Stranded,
            Outcome::Aborted,
            Outcome::Estop,
        ] {
            assert_eq!(serde_json::to_value(o).unwrap(), o.name());
        }
        for r in [
            Reason::Completed,
            Reason::CameraLost,
            Reason::ArmLost,
            Reason::CansatUnreachable,
            Reason::PickupFailed,
            Reason::TimeBudget,
            Reason::CansatNotAboard,
            Reason::FlagUnreachable,
            Reason::DeviceFailure,
            Reason::TimeLimit,
            Reason::NoBehavior,
            Reason::Operator,
            Reason::Estop,
        ] {
            assert_eq!(serde_json::to_value(r).unwrap(), r.name());
        }
    }
}
