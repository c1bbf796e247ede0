//! What one tick reports (`TickReport`): the decision the loop acts on
//! plus everything telemetry shows about how it was reached. Telemetry is
//! built from it once (`Controller::telemetry`), so the controller keeps
//! no per-tick scratch for the ground station.

use super::preconditions::Preconditions;
use super::telemetry::BehaviorTelemetry;
use super::TickOutput;
use crate::devices::ArmCommand;
use crate::geo::Vector2;

/// One tick, as the controller saw and decided it.
#[derive(Debug, Clone, PartialEq)]
pub struct TickReport {
    /// What the loop sends to the devices (its `drive` is the actuator
    /// command after fusion, the fence guard and slew limiting).
    pub output: TickOutput,
    /// The preconditions that chose the abstract behaviour.
    pub preconditions: Preconditions,
    /// Each primitive behaviour's output, marked active when the active
    /// abstract behaviour used it this tick (the observing ones report
    /// their output every tick, used or not).
    pub behaviors: Vec<BehaviorTelemetry>,
    /// The fused trajectory (zero when no abstract behaviour ran, or the
    /// behaviour gave a direct command).
    pub fused: Vector2,
}

/// The primitive behaviours' outputs of this tick: the observing ones'
/// trajectories, filled by `Controller::observe` on every tick (thesis
/// 3.2.1), what the active abstract behaviour fused of them, and the arm
/// command it gave. A local of `tick`, never kept.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct PrimitiveOutputs {
    pub attract: Vector2,
    pub wander: Vector2,
    pub camera: Vector2,
    /// Which trajectories the active abstract behaviour fused this tick;
    /// telemetry marks the others inactive.
    pub fused: Fused,
    /// An arm command to send this tick.
    pub arm: Option<ArmCommand>,
}

/// Which observing behaviours' trajectories went into this tick's fusion.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(super) struct Fused {
    pub attract: bool,
    pub wander: bool,
    pub camera: bool,
}
