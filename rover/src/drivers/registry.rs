//! The driver registry: the one list of driver names a config may use, what
//! kind of device each provides and how it is reached, and `DeviceEntry`,
//! a device's config entry, checked against it.

use crate::devices::DeviceKind;
use serde::{Deserialize, Serialize};

/// Every driver: the simulated world and one per device of the 2007 rover.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Driver {
    /// The simulated world (`sim`), which provides every kind of device.
    Sim,
    Ax2550,
    NmeaGps,
    Cmps03Board,
    ArmBoard,
    XStreamBeacon,
    FrameStream,
    /// A V4L2 camera through OpenCV (built with the `opencv` feature).
    OpenCv,
}

impl Driver {
    pub const ALL: [Driver; 8] = [
        Driver::Sim,
        Driver::Ax2550,
        Driver::NmeaGps,
        Driver::Cmps03Board,
        Driver::ArmBoard,
        Driver::XStreamBeacon,
        Driver::FrameStream,
        Driver::OpenCv,
    ];

    /// The name a config gives it (`[devices.gps] driver = "nmea_gps"`).
    pub fn name(self) -> &'static str {
        match self {
            Driver::Sim => "sim",
            Driver::Ax2550 => "ax2550",
            Driver::NmeaGps => "nmea_gps",
            Driver::Cmps03Board => "cmps03_board",
            Driver::ArmBoard => "arm_board",
            Driver::XStreamBeacon => "xstream_beacon",
            Driver::FrameStream => "frame_stream",
            Driver::OpenCv => "opencv",
        }
    }

    pub fn from_name(name: &str) -> Option<Driver> {
        Driver::ALL.into_iter().find(|d| d.name() == name)
    }

    /// The kind of device it provides; None for the simulated world,
    /// which provides any.
    pub fn kind(self) -> Option<DeviceKind> {
        match self {
            Driver::Sim => None,
            Driver::Ax2550 => Some(DeviceKind::Drive),
            Driver::NmeaGps => Some(DeviceKind::Gps),
            Driver::Cmps03Board => Some(DeviceKind::Compass),
            Driver::ArmBoard => Some(DeviceKind::Arm),
            Driver::XStreamBeacon => Some(DeviceKind::Beacon),
            Driver::FrameStream | Driver::OpenCv => Some(DeviceKind::Blobfinder),
        }
    }

    /// Whether it talks over a serial line (and so takes baud, data bits,
    /// parity and stop bits).
    pub fn is_serial(self) -> bool {
        !matches!(self, Driver::Sim | Driver::FrameStream | Driver::OpenCv)
    }

    /// A realistic port for it, for error messages.
    pub fn example_port(self) -> &'static str {
        match self {
            Driver::Sim | Driver::Ax2550 => "/dev/ttyS0",
            Driver::NmeaGps => "/dev/ttyS1",
            Driver::Cmps03Board => "/dev/ttyS2",
            Driver::ArmBoard => "/dev/ttyS3",
            Driver::XStreamBeacon => "/dev/ttyUSB0",
            Driver::FrameStream => "/run/comeback/camera.sock",
            Driver::OpenCv => "/dev/video0",
        }
    }
}

impl std::fmt::Display for Driver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One device: the driver that provides it and the driver's settings.
/// The line settings are optional: each hardware driver has its device's
/// defaults (docs/devices.md).
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DeviceEntry {
    /// `sim` (the simulated world) or a hardware driver: a [`Driver`] name.
    pub driver: String,
    /// Serial port path (a symlink is fine); for `frame_stream` a Unix
    /// socket or FIFO, for `opencv` a V4L2 device or video file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub port: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baud: Option<u32>,
    /// 5, 6, 7 or 8.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub data_bits: Option<u8>,
    /// `none`, `odd` or `even`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parity: Option<String>,
    /// 1 or 2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_bits: Option<u8>,
    /// How long the driver waits for an answer (or, for streams, for the
    /// next message) before it calls the device silent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timeout_ms: Option<u64>,
}

impl DeviceEntry {
    /// The driver this entry names, if it is one.
    pub fn driver(&self) -> Option<Driver> {
        Driver::from_name(&self.driver)
    }

    /// Whether the simulated world provides this device.
    pub fn is_sim(&self) -> bool {
        self.driver() == Some(Driver::Sim)
    }

    /// Checks the settings of `devices.<kind>`; the error names the field.
    pub fn validate(&self, kind: DeviceKind) -> Result<(), String> {
        let field = |name: &str| format!("devices.{kind}.{name}");
        let Some(driver) = Driver::from_name(&self.driver) else {
            return Err(format!(
                "{}: unknown driver {:?} (known: {})",
                field("driver"),
                self.driver,
                Driver::ALL.map(Driver::name).join(", ")
            ));
        };
        let Some(provides) = driver.kind() else {
            return Ok(()); // the simulated world provides every kind
        };
        if provides != kind {
            let fitting: Vec<&str> = Driver::ALL
                .into_iter()
                .filter(|d| d.kind().is_none_or(|k| k == kind))
                .map(Driver::name)
                .collect();
            return Err(format!(
                "{}: the {} driver provides a {}, not a {kind} ({kind} drivers: {})",
                field("driver"),
                self.driver,
                provides.name(),
                fitting.join(", ")
            ));
        }
        match self.port.as_deref() {
            None | Some("") => {
                return Err(format!(
                    "{}: the {} driver needs a port (a path such as {})",
                    field("port"),
                    self.driver,
                    driver.example_port()
                ))
            }
            Some(_) => {}
        }
        let serial = driver.is_serial();
        let no_line = |name: &str| {
            format!(
                "{}: the {} driver reads a stream, not a serial line; remove it",
                field(name),
                self.driver
            )
        };
        if let Some(b) = self.baud {
            if !serial {
                return Err(no_line("baud"));
            }
            if !(50..=4_000_000).contains(&b) {
                return Err(format!("{}: {b} is outside 50..=4000000", field("baud")));
            }
        }
        if let Some(d) = self.data_bits {
            if !serial {
                return Err(no_line("data_bits"));
            }
            if !(5..=8).contains(&d) {
                return Err(format!("{}: {d} must be 5, 6, 7 or 8", field("data_bits")));
            }
        }
        if let Some(p) = &self.parity {
            if !serial {
                return Err(no_line("parity"));
            }
            if !matches!(p.as_str(), "none" | "odd" | "even") {
                return Err(format!(
                    "{}: {p:?} must be \"none\", \"odd\" or \"even\"",
                    field("parity")
                ));
            }
        }
        if let Some(s) = self.stop_bits {
            if !serial {
                return Err(no_line("stop_bits"));
            }
            if !(1..=2).contains(&s) {
                return Err(format!("{}: {s} must be 1 or 2", field("stop_bits")));
            }
        }
        if let Some(t) = self.timeout_ms {
            if !(1..=60_000).contains(&t) {
                return Err(format!("{}: {t} is outside 1..=60000", field("timeout_ms")));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_parses_back_to_its_driver() {
        for d in Driver::ALL {
            assert_eq!(Driver::from_name(d.name()), Some(d));
        }
        assert_eq!(Driver::from_name("AX2550"), None, "names are exact");
    }

    #[test]
    fn an_entry_is_checked_against_the_driver_it_names() {
        let entry = |driver: &str| DeviceEntry {
            driver: driver.into(),
            port: Some("/dev/ttyS0".into()),
            ..DeviceEntry::default()
        };
        assert!(entry("sim").validate(DeviceKind::Sonar).is_ok());
        assert!(entry("nmea_gps").validate(DeviceKind::Gps).is_ok());
        let e = entry("nmea_gps").validate(DeviceKind::Compass).unwrap_err();
        assert!(e.starts_with("devices.compass.driver:"), "{e}");
        assert!(e.contains("compass drivers: sim, cmps03_board"), "{e}");
        let e = entry("garmin").validate(DeviceKind::Gps).unwrap_err();
        assert!(e.contains("unknown driver \"garmin\""), "{e}");
        let stream = DeviceEntry {
            baud: Some(9600),
            ..entry("frame_stream")
        };
        let e = stream.validate(DeviceKind::Blobfinder).unwrap_err();
        assert!(e.starts_with("devices.blobfinder.baud:"), "{e}");
        let e = DeviceEntry {
            port: None,
            ..entry("xstream_beacon")
        }
        .validate(DeviceKind::Beacon)
        .unwrap_err();
        assert!(e.contains("/dev/ttyUSB0"), "{e}");
    }
}
