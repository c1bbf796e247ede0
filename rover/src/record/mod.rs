//! The run record, `runs/<id>/run.mcap`: every reading the controller
//! consumed, what it decided, its telemetry, the run log, camera frames and
//! positions, on one timeline. Written on the run-log thread
//! (`crate::runlog`) so the control loop only hands values over; read back
//! for the exports (`export`), the API and `comeback replay` (`replay`).
//!
//! The topics, their schemas and the message layout are documented in
//! `docs/runs.md`; `schemas` holds the JSON schemas themselves.

pub mod export;
pub mod frames;
pub mod reader;
pub mod replay;
pub mod schemas;
pub mod sink;
pub mod tick;

use crate::controller::config::RoverConfig;
use crate::controller::telemetry::Telemetry;
use crate::devices::{
    ArmCommand, DeviceHealth, DeviceKind, DeviceStatus, DriveCommand, Frame, Sensors,
};
use crate::geo::{Point, UtmZone};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Topic names (docs/runs.md lists them with their schemas).
pub mod topics {
    pub const INPUT: &str = "/controller/input";
    pub const OUTPUT: &str = "/controller/output";
    pub const TELEMETRY: &str = "/telemetry";
    pub const LOG: &str = "/log";
    pub const CAMERA: &str = "/camera/jpeg";
    pub const ESTIMATE: &str = "/position/estimate";
    pub const GPS: &str = "/position/gps";
    pub const BEACON: &str = "/position/beacon";
    pub const TRUTH: &str = "/position/sim_truth";
    pub const SUMMARY: &str = "/summary";
}

/// A device's health as the controller saw it (the link counters are left
/// out: the controller never reads them, and telemetry carries them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HealthRecord {
    pub kind: DeviceKind,
    pub status: DeviceStatus,
    pub age_s: Option<f64>,
    pub error: Option<String>,
}

impl HealthRecord {
    pub fn of(h: &DeviceHealth) -> Self {
        Self {
            kind: h.kind,
            status: h.status,
            age_s: h.age_s,
            error: h.error.clone(),
        }
    }

    pub fn to_health(&self) -> DeviceHealth {
        DeviceHealth {
            name: self.kind.name().to_string(),
            kind: self.kind,
            status: self.status,
            age_s: self.age_s,
            error: self.error.clone(),
            link: None,
        }
    }
}

/// A command the loop applied to the controller before its tick, in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Control {
    Estop(bool),
    /// A new map, stored as the attachment named here.
    Map {
        name: String,
        attachment: String,
    },
}

/// Everything the controller was given in one tick: replay feeds exactly
/// this back (`/controller/input`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TickInput {
    pub tick: u64,
    pub t: f64,
    pub sensors: Sensors,
    pub health: Vec<HealthRecord>,
    pub controls: Vec<Control>,
    pub hold: bool,
    pub abort: bool,
}

/// What the controller decided in one tick (`/controller/output`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TickDecision {
    pub tick: u64,
    pub t: f64,
    pub drive: DriveCommand,
    pub arm: Option<ArmCommand>,
    pub wants_camera: bool,
    /// The end reason, when the mission ended this tick (snake_case).
    pub end: Option<String>,
    pub active_behavior: Option<u8>,
}

/// One tick's input and decision together, as the control loop hands them
/// to a live relay (`MissionHooks::publish_tick`).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedTick {
    pub input: TickInput,
    pub decision: TickDecision,
}

/// What a fresh controller needs besides the config: the run's metadata
/// record `mission` (its map is the attachment `map.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionRecord {
    pub run_id: String,
    /// The scenario's name, or the config's on a real rover.
    pub label: String,
    pub seed: u64,
    pub config_name: String,
    /// `sim` or `hardware`.
    pub kind: String,
    pub zone: UtmZone,
    pub flag: Option<Point>,
    pub ground_alt_m: f64,
    pub map_name: Option<String>,
    pub devices: Vec<DeviceKind>,
    pub tick_hz: f64,
    /// The mission's time limit (s): the controller's time budget reads it.
    #[serde(default)]
    pub time_limit_s: Option<f64>,
    /// The surveyed start bearing the compass was checked against, map
    /// degrees (none: not surveyed; records before it have none).
    #[serde(default)]
    pub start_bearing_deg: Option<f64>,
    /// Wall clock at the run's mission time 0, ns since the Unix epoch:
    /// every message's log time is this plus its mission time.
    pub start_unix_ns: u64,
}

/// What the control loop hands the run-log thread for the record.
#[derive(Debug)]
pub enum RecordMsg {
    Start {
        mission: Box<MissionRecord>,
        config: Box<RoverConfig>,
        map_json: Option<String>,
    },
    Tick {
        input: Box<TickInput>,
        decision: TickDecision,
        telemetry: Box<Telemetry>,
    },
    /// A camera frame the controller read (encoded to JPEG on the thread).
    Frame {
        t: f64,
        frame: Arc<Frame>,
    },
    Attachment {
        name: String,
        t: f64,
        data: Vec<u8>,
    },
    Summary(serde_json::Value),
}

/// How the record is written.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordOptions {
    /// Write run.mcap at all (benchmarks compare a run without it).
    pub enabled: bool,
    /// At most this many camera frames a second of mission time are kept
    /// (0: none). 2 a second keeps a 30-minute run well under 200 MB.
    pub frame_rate_hz: f64,
    pub jpeg_quality: u8,
}

impl Default for RecordOptions {
    fn default() -> Self {
        Self {
            enabled: true,
            frame_rate_hz: 2.0,
            jpeg_quality: 70,
        }
    }
}

/// Mission seconds to an MCAP log time on the run's timeline.
pub fn log_time_ns(start_unix_ns: u64, t: f64) -> u64 {
    start_unix_ns.saturating_add((t.max(0.0) * 1e9).round() as u64)
}
