//! Real devices: one driver per device of the 2007 rover (thesis Tables
//! 1-1 and 1-2), each opened from its config entry (port, baud, data bits,
//! parity, stop bits, timeout; docs/devices.md has every byte exchange).
//!
//! - [`ax2550`]: RoboteQ AX2550 motor controller (`ax2550`, a `Drive`)
//! - [`nmea_gps`]: NMEA GPS, a Garmin GPS18 (`nmea_gps`, a `Gps`)
//! - [`cmps03_board`]: CMPS03 compass on its BS2pe board (`cmps03_board`)
//! - [`arm_board`]: the pickup arm on its BS2pe board (`arm_board`)
//! - [`xstream_beacon`]: the CanSat's radio through a 9XStream (`xstream_beacon`)
//! - [`frame_stream`]: raw camera frames from a socket or FIFO (`frame_stream`,
//!   a `Camera` behind the vision pipeline's `CameraBlobfinder`)
//! - `opencv_camera`: a V4L2 camera through OpenCV (`opencv`, cargo feature)
//!
//! Shared pieces: [`registry`] (the one list of driver names and
//! `DeviceEntry`), [`serial`] (settings and opening), [`line_port`] (a
//! line-framed serial exchange), [`line_reader`] (framing with resync),
//! [`nmea`] (sentences, also for `gps-decode` via [`nmea_decode`]),
//! [`link_stats`] (what each link carried, from `devices`) and
//! [`device_thread`] (the I/O thread behind every device, with reopening).
//!
//! Every protocol core is generic over its transport (`Read + Write`), so
//! the tests drive them with an in-memory one; `open_device` puts them on
//! real ports.

pub mod arm_board;
pub mod ax2550;
pub mod cmps03_board;
pub mod device_thread;
pub mod frame_stream;
pub mod line_port;
pub mod line_reader;
// The link counters every driver keeps are part of a device's health (`devices`).
pub use crate::devices::link_stats;
pub mod nmea;
pub mod nmea_decode;
pub mod nmea_gps;
// The webcam driver links OpenCV's system libraries: only with the
// `opencv` cargo feature.
#[cfg(feature = "opencv")]
pub mod opencv_camera;
pub mod registry;
pub mod serial;
pub mod xstream_beacon;

#[cfg(test)]
pub(crate) mod test_transport;

pub use device_thread::{DeviceHandle, Exchange, Turn};
pub use link_stats::{LinkStats, LinkStatsSnapshot, Refusal};
pub use serial::{LineDefaults, SerialSettings};

pub use registry::{DeviceEntry, Driver};

use crate::devices::{
    Arm, Beacon, Compass, Device, DeviceError, DeviceErrorKind, DeviceKind, Drive, Gps, Robot,
};
use crate::vision::{CameraBlobfinder, SharedCameraBlobfinder, VisionConfig};
use std::fmt;
use std::sync::Arc;

/// One opened device, ready for the `Robot`.
pub enum OpenedDevice {
    Drive(Box<dyn Drive>),
    Gps(Box<dyn Gps>),
    Compass(Box<dyn Compass>),
    Beacon(Box<dyn Beacon>),
    Arm(Box<dyn Arm>),
    /// Our camera-and-vision blobfinder (every blobfinder driver is one).
    Blobfinder(SharedCameraBlobfinder),
}

impl fmt::Debug for OpenedDevice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            OpenedDevice::Drive(_) => "Drive",
            OpenedDevice::Gps(_) => "Gps",
            OpenedDevice::Compass(_) => "Compass",
            OpenedDevice::Beacon(_) => "Beacon",
            OpenedDevice::Arm(_) => "Arm",
            OpenedDevice::Blobfinder(_) => "Blobfinder",
        })
    }
}

/// A device and the counters of its link.
#[derive(Debug)]
pub struct Opened {
    pub device: OpenedDevice,
    /// None for a device without a link of ours (OpenCV's camera).
    pub link: Option<Arc<LinkStats>>,
    /// How it was opened (`/dev/ttyS0 9600 7E1`), for the log.
    pub description: String,
}

impl Opened {
    /// Puts the device into the robot, with its link counters for telemetry.
    /// A camera blobfinder's other handle is returned, for the run loop.
    pub fn install(self, robot: &mut Robot) -> Option<SharedCameraBlobfinder> {
        let mut camera = None;
        let device = match self.device {
            OpenedDevice::Drive(d) => Device::Drive(d),
            OpenedDevice::Gps(d) => Device::Gps(d),
            OpenedDevice::Compass(d) => Device::Compass(d),
            OpenedDevice::Beacon(d) => Device::Beacon(d),
            OpenedDevice::Arm(d) => Device::Arm(d),
            OpenedDevice::Blobfinder(d) => {
                camera = Some(d.clone());
                Device::Blobfinder(Box::new(d))
            }
        };
        let kind = device.kind();
        robot.install(device);
        if let Some(link) = self.link {
            robot.attach_link_stats(kind, link);
        }
        camera
    }
}

fn config_error(kind: DeviceKind, message: impl Into<String>) -> DeviceError {
    DeviceError::new(kind.name(), DeviceErrorKind::Fault, message)
}

/// Opens a serial device: its port by the configured path now (a missing
/// port is an error, so self-configuration goes on without it), the thread
/// that runs `make`'s exchange on it, and the reopening by the same path.
fn open_serial<E>(
    kind: DeviceKind,
    entry: &DeviceEntry,
    defaults: LineDefaults,
    make: impl FnOnce(serialport::TTYPort, Arc<LinkStats>, &SerialSettings) -> E,
) -> Result<(DeviceHandle<E>, String), DeviceError>
where
    E: Exchange<Transport = serialport::TTYPort>,
{
    let settings =
        SerialSettings::from_entry(entry, defaults).map_err(|m| config_error(kind, m))?;
    let port = serial::open_port(&settings, kind.name())?;
    let stats = Arc::new(LinkStats::new());
    let exchange = make(port, Arc::clone(&stats), &settings);
    let reopen = settings.clone();
    let name = kind.name();
    let handle = DeviceHandle::spawn(
        name,
        exchange,
        Box::new(move || serial::open_port(&reopen, name)),
        stats,
    )?;
    Ok((handle, settings.describe()))
}

/// Opens the device `entry` configures as `kind`. The vision settings are
/// for camera-based blobfinders (frame size, patch, thresholds).
pub fn open_device(
    kind: DeviceKind,
    entry: &DeviceEntry,
    vision: &VisionConfig,
) -> Result<Opened, DeviceError> {
    let driver = match entry.driver() {
        Some(driver) if driver.kind() == Some(kind) => driver,
        _ => {
            return Err(config_error(
                kind,
                format!("no {:?} driver for a {kind} in this build", entry.driver),
            ))
        }
    };
    // Every serial device but the beacon has a default timeout.
    let timeout = |s: &SerialSettings| s.timeout.unwrap_or(std::time::Duration::from_secs(1));
    let opened = |device, stats: &Arc<LinkStats>, description: String| Opened {
        device,
        link: Some(Arc::clone(stats)),
        description,
    };
    match driver {
        Driver::Ax2550 => {
            let (h, desc) = open_serial(kind, entry, LineDefaults::AX2550, |p, st, s| {
                ax2550::Ax2550::new(p, st, timeout(s))
            })?;
            let stats = Arc::clone(h.stats());
            Ok(opened(OpenedDevice::Drive(Box::new(h)), &stats, desc))
        }
        Driver::NmeaGps => {
            let (h, desc) = open_serial(kind, entry, LineDefaults::NMEA_GPS, |p, st, s| {
                nmea_gps::NmeaGps::new(p, st, timeout(s))
            })?;
            let stats = Arc::clone(h.stats());
            Ok(opened(OpenedDevice::Gps(Box::new(h)), &stats, desc))
        }
        Driver::Cmps03Board => {
            let (h, desc) = open_serial(kind, entry, LineDefaults::CMPS03_BOARD, |p, st, s| {
                cmps03_board::Cmps03Board::new(p, st, timeout(s))
            })?;
            let stats = Arc::clone(h.stats());
            Ok(opened(OpenedDevice::Compass(Box::new(h)), &stats, desc))
        }
        Driver::ArmBoard => {
            let (h, desc) = open_serial(kind, entry, LineDefaults::ARM_BOARD, |p, st, s| {
                arm_board::ArmBoard::new(p, st, timeout(s))
            })?;
            let stats = Arc::clone(h.stats());
            Ok(opened(OpenedDevice::Arm(Box::new(h)), &stats, desc))
        }
        Driver::XStreamBeacon => {
            let (h, desc) = open_serial(kind, entry, LineDefaults::XSTREAM, |p, st, s| {
                xstream_beacon::XStreamBeacon::new(p, st, s.timeout)
            })?;
            let stats = Arc::clone(h.stats());
            Ok(opened(OpenedDevice::Beacon(Box::new(h)), &stats, desc))
        }
        Driver::FrameStream => open_frame_stream(kind, entry, vision),
        Driver::OpenCv => open_opencv(kind, entry, vision),
        Driver::Sim => Err(config_error(
            kind,
            "the sim driver is the simulated world's, not hardware",
        )),
    }
}

fn blobfinder(
    kind: DeviceKind,
    camera: Box<dyn crate::devices::Camera>,
    vision: &VisionConfig,
) -> Result<SharedCameraBlobfinder, DeviceError> {
    CameraBlobfinder::new(camera, vision.clone())
        .map(SharedCameraBlobfinder::new)
        .map_err(|e| config_error(kind, format!("vision: {e}")))
}

fn open_frame_stream(
    kind: DeviceKind,
    entry: &DeviceEntry,
    vision: &VisionConfig,
) -> Result<Opened, DeviceError> {
    let path = entry
        .port
        .clone()
        .filter(|p| !p.is_empty())
        .ok_or_else(|| config_error(kind, "the frame_stream driver needs a port"))?;
    let timeout = entry.timeout_ms.map_or(
        frame_stream::DEFAULT_TIMEOUT,
        std::time::Duration::from_millis,
    );
    let source = frame_stream::open_frame_source(&path)?;
    let stats = Arc::new(LinkStats::new());
    let exchange = frame_stream::FrameStream::new(
        source,
        vision.frame_width,
        vision.frame_height,
        Arc::clone(&stats),
        timeout,
    );
    let reopen = path.clone();
    let handle = DeviceHandle::spawn(
        kind.name(),
        exchange,
        Box::new(move || frame_stream::open_frame_source(&reopen)),
        Arc::clone(&stats),
    )?;
    Ok(Opened {
        device: OpenedDevice::Blobfinder(blobfinder(kind, Box::new(handle), vision)?),
        link: Some(stats),
        description: format!(
            "{path} ({}x{} RGB frames)",
            vision.frame_width, vision.frame_height
        ),
    })
}

#[cfg(feature = "opencv")]
fn open_opencv(
    kind: DeviceKind,
    entry: &DeviceEntry,
    vision: &VisionConfig,
) -> Result<Opened, DeviceError> {
    let camera = opencv_camera::OpenCvCamera::open(entry, vision.frame_width, vision.frame_height)?;
    Ok(Opened {
        device: OpenedDevice::Blobfinder(blobfinder(kind, Box::new(camera), vision)?),
        link: None,
        description: format!("{} through OpenCV", entry.port.as_deref().unwrap_or("?")),
    })
}

#[cfg(not(feature = "opencv"))]
fn open_opencv(
    kind: DeviceKind,
    _entry: &DeviceEntry,
    _vision: &VisionConfig,
) -> Result<Opened, DeviceError> {
    Err(config_error(
        kind,
        "the opencv driver: this comeback was built without the opencv feature (cargo build --release --features opencv)",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::{DriveCommand, Reading};
    use serialport::{SerialPort, TTYPort};
    use std::io::{Read, Write};
    use std::time::Duration;

    fn entry(driver: &str, port: &str) -> DeviceEntry {
        DeviceEntry {
            driver: driver.into(),
            port: Some(port.into()),
            timeout_ms: Some(500),
            ..DeviceEntry::default()
        }
    }

    fn wait_for<T>(what: &str, mut f: impl FnMut() -> Option<T>) -> T {
        for _ in 0..1000 {
            if let Some(v) = f() {
                return v;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!("{what}: not within 10 s");
    }

    fn gga() -> Vec<u8> {
        let s = nmea::with_checksum("GPGGA,180431,3947.4394,N,11958.3730,W,1,07,1.1,1231.0,M,,M,,");
        format!("{s}\r\n").into_bytes()
    }

    #[test]
    fn drivers_refuse_the_wrong_kind_and_missing_ports() {
        let vision = VisionConfig::default();
        let e = open_device(DeviceKind::Gps, &entry("ax2550", "/dev/null"), &vision).unwrap_err();
        assert!(e.message.contains("ax2550"), "{e}");
        let e = open_device(
            DeviceKind::Gps,
            &entry("nmea_gps", "/nonexistent/ttyS9"),
            &vision,
        )
        .unwrap_err();
        assert_eq!(e.kind(), DeviceErrorKind::Io);
        assert!(e.message.contains("/nonexistent/ttyS9"), "{e}");
        let e = open_device(
            DeviceKind::Blobfinder,
            &entry("frame_stream", "/nonexistent/cam.sock"),
            &vision,
        )
        .unwrap_err();
        assert!(e.message.contains("/nonexistent/cam.sock"), "{e}");
        #[cfg(not(feature = "opencv"))]
        {
            let e = open_device(
                DeviceKind::Blobfinder,
                &entry("opencv", "/dev/video0"),
                &vision,
            )
            .unwrap_err();
            assert!(e.message.contains("without the opencv feature"), "{e}");
        }
    }

    #[test]
    fn a_gps_on_a_pty_recovers_after_a_replug_through_its_symlink() {
        let dir = std::env::temp_dir().join(format!("comeback-replug-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let link = dir.join("gps");
        let (mut master, slave) = TTYPort::pair().unwrap();
        std::os::unix::fs::symlink(slave.name().unwrap(), &link).unwrap();

        let opened = open_device(
            DeviceKind::Gps,
            &entry("nmea_gps", link.to_str().unwrap()),
            &VisionConfig::default(),
        )
        .unwrap();
        assert!(
            opened.description.contains("4800 8N1"),
            "{}",
            opened.description
        );
        let stats = Arc::clone(opened.link.as_ref().unwrap());
        // The GPS itself, not through a robot: the test wants each read's
        // error, which a robot turns into health.
        let OpenedDevice::Gps(mut gps) = opened.device else {
            panic!("nmea_gps opens a GPS");
        };
        let mut read = || gps.read(1.0);

        master.write_all(&gga()).unwrap();
        let fix: Reading<_> = wait_for("the first fix", || read().ok().flatten());
        assert!(fix.valid && (fix.value.position.lat - 39.790657).abs() < 1e-6);

        // Unplugged: the port hangs up, the device fails.
        drop(master);
        drop(slave);
        let e = wait_for("the failure", || read().err());
        assert_eq!(e.kind(), DeviceErrorKind::Io, "{e}");
        assert!(stats.snapshot().io_errors >= 1);

        // Plugged in again as another pty: the symlink follows it.
        let (mut master, slave) = TTYPort::pair().unwrap();
        let tmp = dir.join("gps.new");
        std::os::unix::fs::symlink(slave.name().unwrap(), &tmp).unwrap();
        std::fs::rename(&tmp, &link).unwrap();
        let fix = wait_for("a fix after the replug", || {
            let _ = master.write_all(&gga());
            read().ok().flatten()
        });
        assert!(fix.valid);
        assert!(stats.snapshot().reopens >= 1);
        drop(gps);
        drop(slave);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_flooded_gps_port_raises_counters_and_still_takes_the_next_fix() {
        use rand::{Rng, SeedableRng};
        let seed: u64 = rand::rng().random();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (mut master, slave) = TTYPort::pair().unwrap();
        let opened = open_device(
            DeviceKind::Gps,
            &DeviceEntry {
                timeout_ms: None,
                ..entry("nmea_gps", &slave.name().unwrap())
            },
            &VisionConfig::default(),
        )
        .unwrap();
        let stats = Arc::clone(opened.link.as_ref().unwrap());
        let mut robot = Robot::default();
        opened.install(&mut robot);
        // Random bytes, 7E1-looking bytes and an endless line, while the
        // control loop keeps reading.
        let mut flood: Vec<u8> = (0..20_000).map(|_| rng.random()).collect();
        flood.extend(test_transport::as_7e1_read_as_8n1(&gga()));
        flood.push(b'$');
        flood.extend(vec![b'9'; 20_000]);
        flood.extend(b"\r\n");
        for chunk in flood.chunks(4096) {
            master.write_all(chunk).unwrap();
            let _ = robot.sense(0.0);
        }
        wait_for("the flood counted", || {
            let s = stats.snapshot();
            (s.refused_by_reason.contains_key("too_long") && s.bytes_discarded > 0).then_some(())
        });
        let fix = wait_for("a fix after the flood", || {
            let _ = master.write_all(&gga());
            robot.sense(1.0).gps
        });
        assert!(fix.valid, "seed {seed}");
        let health = robot.health(1.0);
        let gps = health.iter().find(|h| h.kind == DeviceKind::Gps).unwrap();
        let link = gps.link.clone().expect("gps link");
        assert!(
            link.refused >= 2 && link.error_rate > 0.0,
            "seed {seed}: {link:?}"
        );
        drop(robot);
        drop(slave);
    }

    #[test]
    fn an_ax2550_on_a_pty_is_commanded_and_stopped_on_drop() {
        let (mut master, slave) = TTYPort::pair().unwrap();
        master.set_timeout(Duration::from_millis(20)).unwrap();
        let path = slave.name().unwrap();
        // The controller: echo every character, '+' after each command.
        let done = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let stop = Arc::clone(&done);
        let controller = std::thread::spawn(move || {
            let mut heard = Vec::new();
            let mut line = Vec::new();
            let mut buf = [0u8; 64];
            while !stop.load(std::sync::atomic::Ordering::SeqCst) {
                let n = match master.read(&mut buf) {
                    Ok(n) => n,
                    Err(_) => continue,
                };
                let mut out = Vec::new();
                for &b in &buf[..n] {
                    out.push(b);
                    if b == b'\r' {
                        match line.as_slice() {
                            [] => {}
                            [b'?', _] => out.extend(b"B2\rD6\r"),
                            _ => out.extend(b"+\r"),
                        }
                        if !line.is_empty() {
                            heard.push(String::from_utf8_lossy(&line).to_string());
                        }
                        line.clear();
                    } else {
                        line.push(b);
                    }
                }
                let _ = master.write_all(&out);
            }
            heard
        });
        let opened = open_device(
            DeviceKind::Drive,
            &entry("ax2550", &path),
            &VisionConfig::default(),
        )
        .unwrap();
        assert!(
            opened.description.contains("9600 7E1"),
            "{}",
            opened.description
        );
        let stats = Arc::clone(opened.link.as_ref().unwrap());
        let mut robot = Robot::default();
        opened.install(&mut robot);
        assert!(robot.command_drive(
            DriveCommand {
                speed: 0.5,
                turn: 0.0
            },
            0.0
        ));
        wait_for("the battery volts", || {
            stats.snapshot().values.get("battery_v").copied()
        });
        wait_for("ten acknowledged commands", || {
            (stats.good_count() >= 10).then_some(())
        });
        drop(robot);
        done.store(true, std::sync::atomic::Ordering::SeqCst);
        let heard = controller.join().unwrap();
        assert!(heard.iter().any(|c| c == "!A40"), "{heard:?}");
        assert_eq!(
            heard[heard.len() - 2..],
            ["!A00", "!B00"],
            "zero on both channels last"
        );
        assert!(
            heard.iter().all(|c| !c.starts_with(['^', '%'])),
            "{heard:?}"
        );
        drop(slave);
    }
}
