//! What one tick decided (`TickOutput`) and the phases of a mission.

use super::*;

/// A phase of the mission: an abstract behaviour and when it became active.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Phase {
    pub behavior: u8,
    pub start_s: f64,
}

/// What one tick decided.
#[derive(Debug, Clone, PartialEq)]
pub struct TickOutput {
    pub drive: DriveCommand,
    /// An arm command to send this tick.
    pub arm: Option<ArmCommand>,
    /// Whether camera frames are needed from the next tick on.
    pub wants_camera: bool,
    pub end: Option<EndReason>,
}

impl TickOutput {
    pub(super) fn stop(end: Option<EndReason>) -> Self {
        Self {
            drive: DriveCommand::STOP,
            arm: None,
            wants_camera: false,
            end,
        }
    }
}
