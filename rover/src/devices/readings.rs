//! The values devices produce and accept.

use super::MissionTime;
use crate::geo::LatLon;
use serde::{Deserialize, Serialize};

/// A value from a device with the mission time it was taken at and the
/// device's own verdict on it (a GPS without a fix still reports, invalid).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reading<T> {
    pub value: T,
    pub stamp: MissionTime,
    pub valid: bool,
}

impl<T> Reading<T> {
    pub fn valid(value: T, stamp: MissionTime) -> Self {
        Self {
            value,
            stamp,
            valid: true,
        }
    }

    pub fn invalid(value: T, stamp: MissionTime) -> Self {
        Self {
            value,
            stamp,
            valid: false,
        }
    }
}

/// Normalised drive command. `speed` 1 = full forward, -1 = full reverse;
/// `turn` 1 = full turn rate to the left (counter-clockwise).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DriveCommand {
    pub speed: f64,
    pub turn: f64,
}

impl DriveCommand {
    pub const STOP: DriveCommand = DriveCommand {
        speed: 0.0,
        turn: 0.0,
    };
}

/// A position fix from a GPS receiver.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GpsFix {
    pub position: LatLon,
    /// Altitude above mean sea level, metres.
    pub alt_m: f64,
    /// NMEA fix quality (0 none, 1 GPS, 2 DGPS, ...).
    pub quality: u8,
    pub sats: u8,
    pub hdop: f64,
}

/// A compass bearing: degrees, 0 = North, clockwise (the device's edge
/// convention; `geo::bearing_deg_to_heading` converts it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CompassReading {
    pub bearing_deg: f64,
}

/// One position report from the CanSat.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BeaconReport {
    pub position: LatLon,
    /// Altitude above mean sea level, metres (as its GPS reports it).
    pub alt_m: f64,
    /// The CanSat's own packet counter, when its protocol has one.
    pub packet: Option<u32>,
}

/// One detected colour blob, in image pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Blob {
    pub centroid_x: f64,
    pub centroid_y: f64,
    pub area: u32,
    pub left: u32,
    pub top: u32,
    pub right: u32,
    pub bottom: u32,
    /// Mean colour, 0xRRGGBB.
    pub color: u32,
}

/// The blobs of one camera frame, largest first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlobFrame {
    pub width: u32,
    pub height: u32,
    pub blobs: Vec<Blob>,
}

/// One scan of a sonar array. `ranges[i]` is `None` when transducer `i` is in
/// error; a value at or above `max_range_m` means nothing was heard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SonarScan {
    /// Transducer angles relative to the rover's centre line, radians, left positive.
    pub angles: Vec<f64>,
    pub ranges: Vec<Option<f64>>,
    pub max_range_m: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmCommand {
    Up,
    Down,
}

impl ArmCommand {
    pub fn name(self) -> &'static str {
        match self {
            ArmCommand::Up => "up",
            ArmCommand::Down => "down",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmPosition {
    Up,
    Down,
    Moving,
    Unknown,
}

impl ArmPosition {
    pub fn name(self) -> &'static str {
        match self {
            ArmPosition::Up => "up",
            ArmPosition::Down => "down",
            ArmPosition::Moving => "moving",
            ArmPosition::Unknown => "unknown",
        }
    }
}
