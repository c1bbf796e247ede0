//! `MissionCommand`: what the ground station asks of a running mission,
//! drained by the run loop at the top of each tick.

use crate::planner::Map;
use crate::vision::Calibration;
use std::sync::Arc;

/// What the ground station may ask of a running mission. Commands are
/// drained at the top of each tick; the loop never waits for them.
#[derive(Clone)]
pub enum MissionCommand {
    Start,
    Pause,
    Resume,
    Abort,
    Estop,
    EstopClear,
    /// The operator's words, for the run log.
    Note(String),
    /// A new no-go map to plan on from the next tick (name as in the API).
    SetMap(Arc<Map>, String),
    /// New blobfinder settings from the next frame on; `id` comes back in
    /// the published `CalibrationState` with the outcome, `profile` names
    /// the profile they came from.
    SetCalibration {
        id: u64,
        calibration: Box<Calibration>,
        profile: Option<String>,
    },
}

impl MissionCommand {
    /// Its name in the run log (the API's command names).
    pub fn name(&self) -> &'static str {
        match self {
            MissionCommand::Start => "start",
            MissionCommand::Pause => "pause",
            MissionCommand::Resume => "resume",
            MissionCommand::Abort => "abort",
            MissionCommand::Estop => "estop",
            MissionCommand::EstopClear => "estop_clear",
            MissionCommand::Note(_) => "note",
            MissionCommand::SetMap(..) => "set_map",
            MissionCommand::SetCalibration { .. } => "set_calibration",
        }
    }
}

impl std::fmt::Debug for MissionCommand {
    /// Short forms for the log: a map is named, not dumped.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MissionCommand::Start => f.write_str("Start"),
            MissionCommand::Pause => f.write_str("Pause"),
            MissionCommand::Resume => f.write_str("Resume"),
            MissionCommand::Abort => f.write_str("Abort"),
            MissionCommand::Estop => f.write_str("Estop"),
            MissionCommand::EstopClear => f.write_str("EstopClear"),
            MissionCommand::Note(n) => write!(f, "Note({n:?})"),
            MissionCommand::SetMap(m, name) => write!(f, "SetMap({name} v{})", m.version),
            MissionCommand::SetCalibration { id, profile, .. } => match profile {
                Some(p) => write!(f, "SetCalibration(#{id} profile {p})"),
                None => write!(f, "SetCalibration(#{id})"),
            },
        }
    }
}
