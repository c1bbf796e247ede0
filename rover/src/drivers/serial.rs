//! Serial lines: the settings a driver opens its port with (the config's
//! entry over the device's defaults), opening the port, and reading from
//! any transport without ever blocking a driver thread for long.

use crate::devices::{DeviceError, DeviceErrorKind};
use crate::drivers::registry::DeviceEntry;
use serialport::{DataBits, Parity, SerialPort, StopBits, TTYPort};
use std::io::{self, Read};
use std::time::Duration;

/// How long one read may wait for bytes: short, so a driver thread sees
/// new commands and stop requests promptly.
pub const READ_SLICE: Duration = Duration::from_millis(20);

/// A device's own line settings (docs/devices.md's table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineDefaults {
    pub baud: u32,
    pub data_bits: DataBits,
    pub parity: Parity,
    pub stop_bits: StopBits,
    /// How long the device may stay silent; `None`: it talks when it can.
    pub timeout: Option<Duration>,
}

impl LineDefaults {
    /// RoboteQ AX2550: 9600 7E1, an answer within 250 ms.
    pub const AX2550: LineDefaults = LineDefaults {
        baud: 9600,
        data_bits: DataBits::Seven,
        parity: Parity::Even,
        stop_bits: StopBits::One,
        timeout: Some(Duration::from_millis(250)),
    };
    /// Garmin GPS18: 4800 8N1, a sentence at least every 3 s.
    pub const NMEA_GPS: LineDefaults = LineDefaults {
        baud: 4800,
        data_bits: DataBits::Eight,
        parity: Parity::None,
        stop_bits: StopBits::One,
        timeout: Some(Duration::from_secs(3)),
    };
    /// The CMPS03's BS2pe board: 9600 8N1, a reply within 200 ms.
    pub const CMPS03_BOARD: LineDefaults = LineDefaults {
        baud: 9600,
        data_bits: DataBits::Eight,
        parity: Parity::None,
        stop_bits: StopBits::One,
        timeout: Some(Duration::from_millis(200)),
    };
    /// The arm's BS2pe board: 9600 8N1, an answer within 500 ms.
    pub const ARM_BOARD: LineDefaults = LineDefaults {
        baud: 9600,
        data_bits: DataBits::Eight,
        parity: Parity::None,
        stop_bits: StopBits::One,
        timeout: Some(Duration::from_millis(500)),
    };
    /// MaxStream 9XStream in transparent mode: 9600 8N1, no timeout.
    pub const XSTREAM: LineDefaults = LineDefaults {
        baud: 9600,
        data_bits: DataBits::Eight,
        parity: Parity::None,
        stop_bits: StopBits::One,
        timeout: None,
    };
}

/// Everything needed to open one port.
#[derive(Debug, Clone, PartialEq)]
pub struct SerialSettings {
    pub path: String,
    pub baud: u32,
    pub data_bits: DataBits,
    pub parity: Parity,
    pub stop_bits: StopBits,
    pub timeout: Option<Duration>,
}

impl SerialSettings {
    /// The entry's settings where it has them, the device's defaults
    /// elsewhere. The config loader has checked the values already; this
    /// checks again so a hand-built entry gets the same messages.
    pub fn from_entry(entry: &DeviceEntry, defaults: LineDefaults) -> Result<Self, String> {
        let path = entry
            .port
            .clone()
            .filter(|p| !p.is_empty())
            .ok_or_else(|| format!("the {} driver needs a port", entry.driver))?;
        let data_bits = match entry.data_bits {
            None => defaults.data_bits,
            Some(5) => DataBits::Five,
            Some(6) => DataBits::Six,
            Some(7) => DataBits::Seven,
            Some(8) => DataBits::Eight,
            Some(n) => return Err(format!("data_bits: {n} must be 5, 6, 7 or 8")),
        };
        let parity = match entry.parity.as_deref() {
            None => defaults.parity,
            Some("none") => Parity::None,
            Some("odd") => Parity::Odd,
            Some("even") => Parity::Even,
            Some(p) => {
                return Err(format!(
                    "parity: {p:?} must be \"none\", \"odd\" or \"even\""
                ))
            }
        };
        let stop_bits = match entry.stop_bits {
            None => defaults.stop_bits,
            Some(1) => StopBits::One,
            Some(2) => StopBits::Two,
            Some(n) => return Err(format!("stop_bits: {n} must be 1 or 2")),
        };
        let baud = entry.baud.unwrap_or(defaults.baud);
        if !(50..=4_000_000).contains(&baud) {
            return Err(format!("baud: {baud} is outside 50..=4000000"));
        }
        let timeout = match entry.timeout_ms {
            None => defaults.timeout,
            Some(ms) if (1..=60_000).contains(&ms) => Some(Duration::from_millis(ms)),
            Some(ms) => return Err(format!("timeout_ms: {ms} is outside 1..=60000")),
        };
        Ok(Self {
            path,
            baud,
            data_bits,
            parity,
            stop_bits,
            timeout,
        })
    }

    /// `9600 7E1` style, for logs.
    pub fn describe(&self) -> String {
        let bits = match self.data_bits {
            DataBits::Five => 5,
            DataBits::Six => 6,
            DataBits::Seven => 7,
            DataBits::Eight => 8,
        };
        let parity = match self.parity {
            Parity::None => 'N',
            Parity::Odd => 'O',
            Parity::Even => 'E',
        };
        let stop = match self.stop_bits {
            StopBits::One => 1,
            StopBits::Two => 2,
        };
        format!("{} {} {bits}{parity}{stop}", self.path, self.baud)
    }
}

/// Opens the port as configured, with short reads (`READ_SLICE`), and
/// throws away whatever arrived before the settings took effect.
pub fn open_port(settings: &SerialSettings, device: &str) -> Result<TTYPort, DeviceError> {
    let port = serialport::new(settings.path.as_str(), settings.baud)
        .data_bits(settings.data_bits)
        .parity(settings.parity)
        .stop_bits(settings.stop_bits)
        .flow_control(serialport::FlowControl::None)
        .timeout(READ_SLICE)
        .open_native()
        .map_err(|e| {
            DeviceError::new(
                device,
                DeviceErrorKind::Io,
                format!("cannot open {}: {e}", settings.describe()),
            )
        })?;
    // Best effort: a port that cannot be cleared still works.
    let _ = port.clear(serialport::ClearBuffer::Input);
    Ok(port)
}

/// Reads what has arrived: `Ok(0)` when nothing came within the
/// transport's own wait; the end of the stream (the device hung up) is an
/// error, so it cannot be mistaken for silence.
pub fn read_some<R: Read + ?Sized>(r: &mut R, buf: &mut [u8]) -> io::Result<usize> {
    loop {
        return match r.read(buf) {
            Ok(0) => Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "the other end hung up",
            )),
            Ok(n) => Ok(n),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                ) =>
            {
                Ok(0)
            }
            Err(e) => Err(e),
        };
    }
}

/// An I/O error as a device error.
pub fn io_error(device: &str, what: &str, e: &io::Error) -> DeviceError {
    DeviceError::new(device, DeviceErrorKind::Io, format!("{what}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(driver: &str) -> DeviceEntry {
        DeviceEntry {
            driver: driver.into(),
            port: Some("/dev/ttyS0".into()),
            ..DeviceEntry::default()
        }
    }

    #[test]
    fn the_entry_overrides_the_device_defaults() {
        let s = SerialSettings::from_entry(&entry("ax2550"), LineDefaults::AX2550).unwrap();
        assert_eq!(s.describe(), "/dev/ttyS0 9600 7E1");
        assert_eq!(s.timeout, Some(Duration::from_millis(250)));
        let e = DeviceEntry {
            baud: Some(19200),
            data_bits: Some(8),
            parity: Some("none".into()),
            stop_bits: Some(2),
            timeout_ms: Some(50),
            ..entry("ax2550")
        };
        let s = SerialSettings::from_entry(&e, LineDefaults::AX2550).unwrap();
        assert_eq!(s.describe(), "/dev/ttyS0 19200 8N2");
        assert_eq!(s.timeout, Some(Duration::from_millis(50)));
    }

    #[test]
    fn bad_settings_name_the_field() {
        let cases = [
            (
                DeviceEntry {
                    parity: Some("mark".into()),
                    ..entry("nmea_gps")
                },
                "parity",
            ),
            (
                DeviceEntry {
                    data_bits: Some(9),
                    ..entry("nmea_gps")
                },
                "data_bits",
            ),
            (
                DeviceEntry {
                    port: None,
                    ..entry("nmea_gps")
                },
                "port",
            ),
        ];
        for (e, field) in cases {
            let msg = SerialSettings::from_entry(&e, LineDefaults::NMEA_GPS).unwrap_err();
            assert!(msg.contains(field), "{msg}");
        }
    }

    #[test]
    fn a_missing_port_is_an_io_error_naming_the_path() {
        let s = SerialSettings::from_entry(
            &DeviceEntry {
                port: Some("/nonexistent/ttyX".into()),
                ..entry("nmea_gps")
            },
            LineDefaults::NMEA_GPS,
        )
        .unwrap();
        let e = open_port(&s, "gps").unwrap_err();
        assert_eq!(e.kind(), DeviceErrorKind::Io);
        assert!(e.message.contains("/nonexistent/ttyX 4800 8N1"), "{e}");
    }

    #[test]
    fn pty_ports_keep_the_line_speed_and_stop_bits_the_driver_asked_for() {
        // A pty ignores the line settings on the wire but keeps baud and
        // stop bits in its termios, so the port's getters show what the
        // driver set. (Linux forces 8 data bits without parity on every pty,
        // so those two are checked on the settings handed to the builder.)
        let (_master, slave) = TTYPort::pair().expect("pty pair");
        let path = slave.name().expect("slave has a name");
        for (defaults, stop, bits, parity, baud) in [
            (
                LineDefaults::AX2550,
                None,
                DataBits::Seven,
                Parity::Even,
                9600,
            ),
            (
                LineDefaults::NMEA_GPS,
                Some(2),
                DataBits::Eight,
                Parity::None,
                4800,
            ),
        ] {
            let e = DeviceEntry {
                port: Some(path.clone()),
                stop_bits: stop,
                ..entry("any")
            };
            let s = SerialSettings::from_entry(&e, defaults).unwrap();
            assert_eq!((s.data_bits, s.parity), (bits, parity));
            let port = open_port(&s, "test").expect("opens the pty");
            assert_eq!(port.baud_rate().unwrap(), baud);
            let want_stop = if stop == Some(2) {
                StopBits::Two
            } else {
                StopBits::One
            };
            assert_eq!(port.stop_bits().unwrap(), want_stop);
            assert_eq!(port.name().as_deref(), Some(path.as_str()));
        }
    }

    #[test]
    fn silence_is_zero_bytes_and_a_hang_up_is_an_error() {
        struct Silent;
        impl Read for Silent {
            fn read(&mut self, _: &mut [u8]) -> io::Result<usize> {
                Err(io::ErrorKind::TimedOut.into())
            }
        }
        let mut buf = [0u8; 8];
        assert_eq!(read_some(&mut Silent, &mut buf).unwrap(), 0);
        let mut empty: &[u8] = &[];
        assert_eq!(
            read_some(&mut empty, &mut buf).unwrap_err().kind(),
            io::ErrorKind::UnexpectedEof
        );
    }
}
