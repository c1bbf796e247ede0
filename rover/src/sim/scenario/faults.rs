//! Obstacles and the faults a scenario injects into its devices.

use serde::{Deserialize, Serialize};

/// A round obstacle (rock, traffic cone) that sonar sees and the rover hits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    pub lat: f64,
    pub lon: f64,
    pub radius_m: f64,
}

/// Which device a fault hits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultDevice {
    Gps,
    Compass,
    Beacon,
    Drive,
    Sonar,
    Arm,
    /// The camera behind the blobfinder (a USB cable pulled out).
    Camera,
}

impl FaultDevice {
    pub fn name(self) -> &'static str {
        match self {
            FaultDevice::Gps => "gps",
            FaultDevice::Compass => "compass",
            FaultDevice::Beacon => "beacon",
            FaultDevice::Drive => "drive",
            FaultDevice::Sonar => "sonar",
            FaultDevice::Arm => "arm",
            FaultDevice::Camera => "camera",
        }
    }
}

/// What the fault does while it is active.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// Calls return `Err` (kind `Io`): the port is gone.
    Error,
    /// Calls return `Ok(None)` (reads) or are ignored (commands).
    Silence,
    /// GPS/compass keep reporting their last value.
    Stuck,
    /// Compass reads offset by `value_deg`.
    Bias,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fault {
    pub device: FaultDevice,
    pub at_s: f64,
    /// How long it lasts; absent = until the end of the run.
    #[serde(default)]
    pub duration_s: Option<f64>,
    pub kind: FaultKind,
    #[serde(default)]
    pub value_deg: Option<f64>,
}

impl Fault {
    /// Whether the fault is in effect at mission time `t`.
    pub fn active_at(&self, t: f64) -> bool {
        t >= self.at_s && self.duration_s.is_none_or(|d| t < self.at_s + d)
    }
}
