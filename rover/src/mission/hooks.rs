//! `MissionHooks`: how a run talks to whoever hosts it (the ground-station
//! server, a test, nobody): commands in; configuration, telemetry, log
//! records, camera frames and the calibration state out.

use super::*;
use crate::controller::self_config::Tasks;
use crate::controller::telemetry::Telemetry;
use crate::geo::Point;
use crate::record::RecordedTick;
use crate::runlog::LogTap;
use crate::vision::{CalibrationState, VisionView};
use serde::Serialize;
use std::path::Path;
use std::sync::Arc;

/// The loop's window onto whoever watches it (the HTTP server). The
/// default does nothing, which is what a headless run wants.
pub trait MissionHooks {
    /// The run's id and log path, once known.
    fn run_started(&mut self, _run_id: &str, _log_path: &Path) {}
    /// The wall clock at the run's mission time 0 (ns since the Unix
    /// epoch): the record stamps every message with this plus its mission
    /// time (`record::log_time_ns`), and so may whoever relays the run.
    fn time_zero(&mut self, _start_unix_ns: u64) {}
    /// Commands that arrived since the last tick.
    fn commands(&mut self) -> Vec<MissionCommand> {
        Vec::new()
    }
    /// Whether anyone looks at telemetry (building it costs a little).
    fn wants_telemetry(&self) -> bool {
        false
    }
    fn publish(&mut self, _telemetry: Telemetry) {}
    /// Whether anyone wants each tick's controller input and decision
    /// (building them costs a copy of the sensor readings).
    fn wants_ticks(&self) -> bool {
        false
    }
    /// One tick's input and decision, as the record has them. Must not block.
    fn publish_tick(&mut self, _tick: Arc<RecordedTick>) {}
    /// Each run-log record, as written to the log.
    fn log_tap(&self) -> Option<LogTap> {
        None
    }
    fn finished(&mut self, _summary: &Summary) {}
    /// In simulation, the rover's true path (mission frame) at the end.
    fn sim_track(&mut self, _path: &[Point]) {}
    /// The devices found and the self-configuration decisions.
    fn configured(&mut self, _config: &ConfigReport) {}
    /// Whether someone watches the camera (the calibration page). The loop
    /// then reads the camera even when the controller does not need it, at
    /// most `VIEW_FPS` times a wall-clock second, and hands each processed
    /// frame to `publish_frame`.
    fn wants_frames(&self) -> bool {
        false
    }
    /// One processed frame for the watchers. Must not block.
    fn publish_frame(&mut self, _view: VisionView) {}
    /// The blobfinder's calibration: at the start and after every
    /// `SetCalibration` (with its outcome). Only for a camera blobfinder.
    fn calibration(&mut self, _state: &CalibrationState) {}
}

/// The most frames a second the loop captures for watchers alone (the
/// frames API serves at most 15 a second to any client).
pub const VIEW_FPS: f64 = 15.0;

/// What `/api/config` shows: the devices the rover opened and what
/// self-configuration made of them.
#[derive(Debug, Clone, Serialize)]
pub struct ConfigReport {
    pub config_name: String,
    pub devices: Vec<crate::devices::DeviceKind>,
    pub problems: Vec<String>,
    pub tasks: Tasks,
}

/// A headless run: nobody watches.
#[derive(Debug, Default)]
pub struct Headless;

impl MissionHooks for Headless {}
