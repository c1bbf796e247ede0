//! The controller's snapshot of everything it knows and decides, built in
//! a tick when someone reads it: the ground station, the run record, the
//! run log's position line. `Controller::telemetry` builds it once from
//! the tick's `TickReport` and the `LoopFacts` that only the mission loop
//! knows (ready or paused, tick timing, the simulator's truth, the vision
//! summary).
//! Field names and units are the ones the ground-station API documents.

use crate::devices::{DeviceHealth, DriveCommand};
/// The blobfinder's part, defined beside the vision pipeline that fills it.
pub use crate::vision::telemetry::{PatchTelemetry, VisionTelemetry};
use serde::Serialize;
use std::collections::BTreeMap;

/// Where a mission stands. An ended one says how in `Telemetry::outcome`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MissionState {
    /// Before the first tick.
    #[default]
    Starting,
    /// Waiting for the ground station's start.
    Ready,
    Running,
    Paused,
    Ended,
}

impl MissionState {
    pub fn name(self) -> &'static str {
        match self {
            MissionState::Starting => "starting",
            MissionState::Ready => "ready",
            MissionState::Running => "running",
            MissionState::Paused => "paused",
            MissionState::Ended => "ended",
        }
    }
}

/// The mission loop's own state: the controller sees only "hold".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LoopState {
    /// Waiting for the ground station's Start.
    WaitingForStart,
    #[default]
    Running,
    Paused,
}

/// What only the mission loop knows, for the telemetry of one tick. The
/// default is a loop that runs and measures nothing (tests, replay).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LoopFacts {
    pub loop_state: LoopState,
    pub tick_overruns: u64,
    pub last_tick_ms: f64,
    pub worst_tick_ms: f64,
    pub tick_period_ms: Option<f64>,
    pub time_limit_s: Option<f64>,
    pub published_unix_ms: f64,
    pub sim: Option<SimTelemetry>,
    pub vision: Option<VisionTelemetry>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Telemetry {
    /// Mission clock, seconds.
    pub t: f64,
    pub mission_state: MissionState,
    /// 1, 2, 3 or null.
    pub active_behavior: Option<u8>,
    pub preconditions: BTreeMap<&'static str, bool>,
    pub rover: Option<RoverTelemetry>,
    pub beacon: BeaconTelemetry,
    pub planner: PlannerTelemetry,
    pub behaviors: Vec<BehaviorTelemetry>,
    pub fused: FusedTelemetry,
    /// The drive command sent.
    pub actuator: DriveCommand,
    pub devices: Vec<DeviceHealth>,
    pub distances: Distances,
    pub estop: bool,
    /// How the mission ended (null while it runs), by the controller's belief.
    pub outcome: Option<super::outcome::Verdict>,
    /// Why the CanSat was given up (the rover then heads home), if it was.
    pub given_up: Option<super::outcome::Reason>,
    /// Where the heading comes from.
    pub heading: HeadingTelemetry,
    /// The fence guard: `clear`, `turning_away` or `leaving`.
    pub fence: &'static str,
    pub map: Option<MapTelemetry>,
    /// [lat, lon] of the flag the rover returns to.
    pub flag: Option<[f64; 2]>,
    /// Ticks that took longer than their period since the run started.
    pub tick_overruns: u64,
    /// Wall time the previous tick took to compute, ms.
    pub last_tick_ms: f64,
    /// Wall clock when this snapshot was published, ms since the Unix epoch.
    pub published_unix_ms: f64,
    /// The simulator's truth (absent on a real rover).
    pub sim: Option<SimTelemetry>,
    /// The camera blobfinder's last frame (absent without one).
    pub vision: Option<VisionTelemetry>,
    /// What the rover is doing and why, in words.
    pub status: StatusTelemetry,
    /// The abstract behaviours so far, each with the time it began.
    pub phases: Vec<super::Phase>,
    /// The mission's time limit, seconds (null when the mission sets none).
    pub time_limit_s: Option<f64>,
    /// The wall-clock period of one tick at the current pace, ms (null
    /// when the loop runs as fast as it can).
    pub tick_period_ms: Option<f64>,
    /// The slowest tick so far, ms of wall time.
    pub worst_tick_ms: f64,
}

/// The status line (see controller/status.rs).
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct StatusTelemetry {
    /// Stable name: waiting_for_beacon, following_descent, planning, following_path,
    /// driving_direct, no_path, dwelling, short_game, returning,
    /// holding_estop, holding_paused, holding_device, starting, ended.
    pub code: &'static str,
    /// The sentence shown on the console.
    pub text: String,
    /// The devices a device-failure hold waits for.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub devices: Vec<String>,
    /// [k, n]: following path leg k of n.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub leg: Option<[usize; 2]>,
}

/// The heading source: `compass` (plus the offset) or `gps_course`
/// (the compass is distrusted).
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct HeadingTelemetry {
    pub source: &'static str,
    /// Added to the compass bearing: configured plus learned, degrees.
    pub compass_offset_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct SimTelemetry {
    /// [lat, lon] of the rover's true position.
    pub rover: Option<[f64; 2]>,
    /// [lat, lon] of the CanSat's true position.
    pub cansat: Option<[f64; 2]>,
    pub cansat_alt_agl_m: f64,
    pub cansat_landed: bool,
    pub cansat_in_basket: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoverTelemetry {
    pub lat: f64,
    pub lon: f64,
    pub easting: f64,
    pub northing: f64,
    /// Compass convention: 0 = north, clockwise, degrees.
    pub bearing_deg: f64,
    pub speed_mps: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct BeaconTelemetry {
    /// NONE, TENTATIVE or GOOD.
    pub state: String,
    pub lat: Option<f64>,
    pub lon: Option<f64>,
    pub alt_m: Option<f64>,
    pub age_s: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct PlannerTelemetry {
    /// [[lat, lon], ...] of the current route.
    pub path: Vec<[f64; 2]>,
    /// [lat, lon] of the waypoint waypoint_attract steers for.
    pub waypoint: Option<[f64; 2]>,
    pub status: String,
    pub age_s: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BehaviorTelemetry {
    pub name: &'static str,
    pub active: bool,
    pub magnitude: f64,
    pub direction_deg: f64,
    pub weight: f64,
    pub state: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct FusedTelemetry {
    pub magnitude: f64,
    /// Relative to the rover's heading, left positive, degrees.
    pub direction_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Distances {
    /// From the estimated position to the CanSat estimate, metres.
    pub to_cansat_m: Option<f64>,
    pub to_flag_m: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MapTelemetry {
    /// The map's name in the API (its file name without `.json`).
    pub name: String,
    /// The title stored in the map file.
    pub title: String,
    pub version: u64,
}
