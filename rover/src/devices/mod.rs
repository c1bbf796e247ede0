//! Device interfaces: one narrow trait per kind of device, the reading types
//! they produce, and the `Robot` that bundles whichever devices exist.
//!
//! The controller only ever sees these traits (Player's proxies); a simulated
//! world, serial drivers or a replayed log sit behind them. A device answers
//! `Ok(None)` when it has nothing fresh, `Err` when it has failed; readings
//! carry the mission time at which they were taken and whether the device
//! itself considers them valid.

mod frame;
pub mod link_stats;
mod readings;
mod robot;

pub use frame::{Frame, FrameSizeError};

pub use readings::*;
pub use robot::{Device, DeviceHealth, DeviceStatus, Robot, Sensors};

use std::fmt;

/// Mission time in seconds since the run started.
pub type MissionTime = f64;

/// What went wrong with a device; `kind()` lets callers branch without
/// matching on message text (embedded-hal style).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{device}: {message}")]
pub struct DeviceError {
    pub device: String,
    pub kind: DeviceErrorKind,
    pub message: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceErrorKind {
    /// The transport failed (port gone, I/O error).
    Io,
    /// Nothing arrived within the device's timeout.
    Timeout,
    /// Bytes arrived but did not make sense.
    Protocol,
    /// The device reported a fault of its own.
    Fault,
}

impl DeviceError {
    pub fn new(device: &str, kind: DeviceErrorKind, message: impl Into<String>) -> Self {
        Self {
            device: device.to_string(),
            kind,
            message: message.into(),
        }
    }

    pub fn kind(&self) -> DeviceErrorKind {
        self.kind
    }
}

/// The kinds of device a rover may have (Table 3-1's columns, and the
/// basket sensor the thesis wished for).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum DeviceKind {
    Drive,
    Gps,
    Compass,
    Beacon,
    Blobfinder,
    Sonar,
    Arm,
    /// A contact or RFID sensor in the basket: is the CanSat aboard?
    Basket,
}

impl DeviceKind {
    pub const ALL: [DeviceKind; 8] = [
        DeviceKind::Drive,
        DeviceKind::Gps,
        DeviceKind::Compass,
        DeviceKind::Beacon,
        DeviceKind::Blobfinder,
        DeviceKind::Sonar,
        DeviceKind::Arm,
        DeviceKind::Basket,
    ];

    pub fn name(self) -> &'static str {
        match self {
            DeviceKind::Drive => "drive",
            DeviceKind::Gps => "gps",
            DeviceKind::Compass => "compass",
            DeviceKind::Beacon => "beacon",
            DeviceKind::Blobfinder => "blobfinder",
            DeviceKind::Sonar => "sonar",
            DeviceKind::Arm => "arm",
            DeviceKind::Basket => "basket",
        }
    }
}

impl fmt::Display for DeviceKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Drive motors: speed and turn, both normalised to [-1, 1].
pub trait Drive: Send {
    fn command(&mut self, cmd: DriveCommand, now: MissionTime) -> Result<(), DeviceError>;
    /// Brings the motors to rest; drivers also do this on drop.
    fn stop(&mut self, now: MissionTime) -> Result<(), DeviceError> {
        self.command(DriveCommand::STOP, now)
    }
}

/// The rover's own GPS receiver.
pub trait Gps: Send {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<GpsFix>>, DeviceError>;
}

/// Magnetic compass.
pub trait Compass: Send {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<CompassReading>>, DeviceError>;
}

/// The CanSat's radio: position reports relayed from its own GPS.
pub trait Beacon: Send {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<BeaconReport>>, DeviceError>;
}

/// Colour-blob detector (camera + vision, or a smart camera).
pub trait Blobfinder: Send {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<BlobFrame>>, DeviceError>;
}

/// Ultrasonic ranger array.
pub trait Sonar: Send {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<SonarScan>>, DeviceError>;
}

/// A camera: the frame source behind a camera-based blobfinder. It
/// captures only when asked, so a camera nobody watches costs nothing.
pub trait Camera: Send {
    fn capture(&mut self, now: MissionTime) -> Result<Option<Reading<Frame>>, DeviceError>;

    /// Which of `CameraControls` this camera can apply.
    fn supported_controls(&self) -> CameraControlSupport {
        CameraControlSupport::default()
    }

    /// Applies the controls that are `Some`; `None` leaves a control as the
    /// device has it. A camera without controls accepts only "change nothing".
    fn set_controls(&mut self, controls: &CameraControls) -> Result<(), DeviceError> {
        let unsupported = controls.unsupported_by(self.supported_controls());
        if unsupported.is_empty() {
            Ok(())
        } else {
            Err(DeviceError::new(
                "camera",
                DeviceErrorKind::Fault,
                format!("this camera has no {} control", unsupported.join(", ")),
            ))
        }
    }
}

/// Camera settings from a calibration profile (the V4L2 controls a field
/// team touches as the light changes). `None` means "leave it to the camera".
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraControls {
    /// Sensor gain as a fraction of the device's range, 0..=1.
    pub gain: Option<f64>,
    /// Manual exposure time in milliseconds (auto exposure when `None`).
    pub exposure_ms: Option<f64>,
    /// Hold the white balance where it is (auto white balance off).
    pub white_balance_lock: Option<bool>,
}

/// Which controls a camera has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct CameraControlSupport {
    pub gain: bool,
    pub exposure: bool,
    pub white_balance_lock: bool,
}

impl CameraControls {
    /// Checks ranges; the error names the field.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if let Some(g) = self.gain {
            if !(g.is_finite() && (0.0..=1.0).contains(&g)) {
                return Err(("gain", format!("must be in 0..=1, got {g}")));
            }
        }
        if let Some(e) = self.exposure_ms {
            if !(e.is_finite() && e > 0.0 && e <= 10_000.0) {
                return Err(("exposure_ms", format!("must be in (0, 10000], got {e}")));
            }
        }
        Ok(())
    }

    /// The names of the requested controls `support` lacks.
    pub fn unsupported_by(&self, support: CameraControlSupport) -> Vec<&'static str> {
        let mut missing = Vec::new();
        if self.gain.is_some() && !support.gain {
            missing.push("gain");
        }
        if self.exposure_ms.is_some() && !support.exposure {
            missing.push("exposure");
        }
        if self.white_balance_lock.is_some() && !support.white_balance_lock {
            missing.push("white_balance_lock");
        }
        missing
    }
}

/// The basket sensor: true when the CanSat is in the basket (thesis 4.2
/// asks for "a more definitive way to know" than trusting the arm).
pub trait Basket: Send {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<bool>>, DeviceError>;
}

/// The one-degree-of-freedom pickup arm.
pub trait Arm: Send {
    fn command(&mut self, cmd: ArmCommand, now: MissionTime) -> Result<(), DeviceError>;
    fn status(&mut self, now: MissionTime) -> Result<Option<Reading<ArmPosition>>, DeviceError>;
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Fixed;
    impl Camera for Fixed {
        fn capture(&mut self, _now: MissionTime) -> Result<Option<Reading<Frame>>, DeviceError> {
            Ok(None)
        }
    }

    #[test]
    fn a_camera_without_controls_refuses_them_by_name() {
        let mut cam = Fixed;
        assert!(cam.set_controls(&CameraControls::default()).is_ok());
        let e = cam
            .set_controls(&CameraControls {
                gain: Some(0.5),
                white_balance_lock: Some(true),
                ..CameraControls::default()
            })
            .unwrap_err();
        assert!(e.message.contains("gain, white_balance_lock"), "{e}");
    }

    #[test]
    fn control_ranges_are_checked() {
        let bad_gain = CameraControls {
            gain: Some(1.5),
            ..CameraControls::default()
        };
        assert_eq!(bad_gain.validate().unwrap_err().0, "gain");
        let bad_exposure = CameraControls {
            exposure_ms: Some(0.0),
            ..CameraControls::default()
        };
        assert_eq!(bad_exposure.validate().unwrap_err().0, "exposure_ms");
    }
}
