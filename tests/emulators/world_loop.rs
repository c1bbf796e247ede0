//! The hardware-in-the-loop rig: a simulated world stepped in real time,
//! closed in a loop through the device emulators. The process under test
//! (`comeback run`) sees only serial ports and a camera socket:
//!
//! - the AX2550 emulator's channels drive the simulated rover;
//! - the GPS emulator reports each of the world's GPS fixes (the sim's
//!   noise models, at the scenario's rate) as NMEA, the compass board the world's compass bearing, the
//!   beacon the CanSat's reports as CSV lines;
//! - the arm board moves the world's arm;
//! - the camera stream serves the world's rendered frames.
//!
//! A stepper thread advances the world every `STEP` of wall time, applies
//! the AX2550's current command, and hands each fresh sensor reading to
//! its emulator. Scenario faults show as the devices would show them: a
//! failing GPS or beacon goes quiet, a failing compass answers `$ERR,I2C`.

use super::arm_board::{ArmBoard, ArmMechanism};
use super::ax2550::{Ax2550, StartMode};
use super::beacon::{BeaconFormat, XStreamBeacon};
use super::camera_stream::{CameraStream, FrameSource};
use super::compass_board::CompassBoard;
use super::gps::GpsReceiver;
use super::rover_config::{self, default_line, driver_for, DeviceSpec};
use super::runner::{Emulator, LinkStats, SerialDevice};
use rover::controller::config::RoverConfig;
use rover::devices::{Arm, ArmCommand, ArmPosition, Camera, DeviceKind, Frame};
use rover::geo::{LatLon, UtmZone};
use rover::sim::{Scenario, SimWorld, Truth};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Wall time between world steps (the world's own step is 0.02 s too).
pub const STEP: Duration = Duration::from_millis(20);

/// The CanSat team's name in the beacon's CSV lines.
const TEAM: &str = "NEVADASAT";

/// A serial emulator as the tests see it, whatever the device.
pub trait Port {
    fn name(&self) -> &str;
    fn link(&self) -> &Path;
    fn inject(&self, bytes: &[u8]);
    fn stats(&self) -> LinkStats;
}

impl<D: SerialDevice> Port for Emulator<D> {
    fn name(&self) -> &str {
        Emulator::name(self)
    }
    fn link(&self) -> &Path {
        Emulator::link(self)
    }
    fn inject(&self, bytes: &[u8]) {
        Emulator::inject(self, bytes)
    }
    fn stats(&self) -> LinkStats {
        Emulator::stats(self)
    }
}

/// The world's arm behind the arm board.
struct WorldArm {
    world: SimWorld,
    arm: Box<dyn Arm>,
}

impl ArmMechanism for WorldArm {
    fn command(&mut self, cmd: ArmCommand) {
        if let Err(e) = self.arm.command(cmd, self.world.time()) {
            eprintln!("hil: the simulated arm refused {cmd:?}: {e}");
        }
    }

    fn position(&mut self) -> ArmPosition {
        match self.arm.status(self.world.time()) {
            Ok(Some(r)) => r.value,
            _ => ArmPosition::Unknown,
        }
    }
}

/// The world's camera behind the camera stream: a frame whenever the
/// world's clock makes one due.
struct WorldCamera {
    world: SimWorld,
    camera: Box<dyn Camera>,
}

impl FrameSource for WorldCamera {
    fn poll(&mut self) -> Option<Frame> {
        match self.camera.capture(self.world.time()) {
            Ok(Some(r)) => Some(r.value),
            _ => None,
        }
    }
}

/// Everything a hardware-in-the-loop test runs beside `comeback run`.
#[derive(Debug)]
pub struct HilRig {
    pub dir: PathBuf,
    pub scenario: Scenario,
    pub world: SimWorld,
    pub drive: Emulator<Ax2550>,
    pub gps: Emulator<GpsReceiver>,
    pub compass: Emulator<CompassBoard>,
    pub arm: Emulator<ArmBoard>,
    pub beacon: Emulator<XStreamBeacon>,
    pub camera: CameraStream,
    stop: Arc<AtomicBool>,
    stepper: Option<JoinHandle<()>>,
}

impl HilRig {
    /// Builds the world for `scenario` with `seed` (in the zone of its
    /// start), puts every emulator on a link under `dir`, and starts the
    /// clock.
    pub fn start(scenario: Scenario, seed: u64, dir: &Path) -> io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let zone = UtmZone::of(LatLon::new(scenario.start.lat, scenario.start.lon))
            .map_err(|e| io::Error::other(format!("scenario start: {e}")))?;
        let world = SimWorld::new(&scenario, seed, zone);
        let drive = Emulator::spawn(dir, "drive", Ax2550::new(StartMode::RcOrAnalog))?;
        let gps = Emulator::spawn(dir, "gps", GpsReceiver::pushed())?;
        let compass = Emulator::spawn(dir, "compass", CompassBoard::new(None))?;
        let arm = Emulator::spawn(
            dir,
            "arm",
            ArmBoard::new(Box::new(WorldArm {
                world: world.clone(),
                arm: world.open_arm(),
            })),
        )?;
        let beacon = Emulator::spawn(dir, "beacon", XStreamBeacon::new(TEAM, BeaconFormat::Csv))?;
        let camera = CameraStream::spawn(
            &dir.join("camera.sock"),
            Box::new(WorldCamera {
                world: world.clone(),
                camera: world.open_camera(),
            }),
        )?;
        let stop = Arc::new(AtomicBool::new(false));
        let stepper = Stepper {
            world: world.clone(),
            drive: drive.shared(),
            gps: gps.shared(),
            compass: compass.shared(),
            beacon: beacon.shared(),
        };
        let thread = std::thread::Builder::new()
            .name("hil-world".into())
            .spawn({
                let stop = stop.clone();
                move || stepper.run(&stop)
            })?;
        Ok(Self {
            dir: dir.to_path_buf(),
            scenario,
            world,
            drive,
            gps,
            compass,
            arm,
            beacon,
            camera,
            stop,
            stepper: Some(thread),
        })
    }

    /// The serial emulators, for tests that treat every port alike.
    pub fn ports(&self) -> [&dyn Port; 5] {
        [
            &self.drive,
            &self.gps,
            &self.compass,
            &self.arm,
            &self.beacon,
        ]
    }

    /// The devices as the rover config names them.
    pub fn devices(&self) -> Vec<DeviceSpec> {
        let serial = [
            (DeviceKind::Drive, self.drive.link()),
            (DeviceKind::Gps, self.gps.link()),
            (DeviceKind::Compass, self.compass.link()),
            (DeviceKind::Arm, self.arm.link()),
            (DeviceKind::Beacon, self.beacon.link()),
            (DeviceKind::Blobfinder, self.camera.path()),
        ];
        serial
            .into_iter()
            .filter_map(|(kind, port)| {
                Some(DeviceSpec {
                    kind,
                    driver: driver_for(kind)?,
                    port: port.to_path_buf(),
                    line: default_line(kind),
                })
            })
            .collect()
    }

    /// Writes the rover config for `comeback run` into the rig's folder:
    /// `base`'s tasks, weights and vision, the emulated devices, and the
    /// camera calibrated in this world's light.
    pub fn write_config(&self, base: &Path) -> Result<PathBuf, String> {
        let cfg = RoverConfig::load(base).map_err(|e| e.to_string())?;
        let reference = rover_config::calibrate(&self.world, &cfg);
        rover_config::write(base, &self.devices(), &reference, &self.dir)
    }

    /// The world's mission time (wall seconds since the rig started).
    pub fn time(&self) -> f64 {
        self.world.time()
    }

    pub fn truth(&self) -> Truth {
        self.world.truth()
    }

    /// Stops the clock and every emulator.
    pub fn stop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.stepper.take() {
            let _ = t.join();
        }
        self.camera.stop();
        self.drive.stop();
        self.gps.stop();
        self.compass.stop();
        self.arm.stop();
        self.beacon.stop();
    }
}

impl Drop for HilRig {
    fn drop(&mut self) {
        self.stop();
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// The stepper thread's handles.
struct Stepper {
    world: SimWorld,
    drive: Arc<Mutex<Ax2550>>,
    gps: Arc<Mutex<GpsReceiver>>,
    compass: Arc<Mutex<CompassBoard>>,
    beacon: Arc<Mutex<XStreamBeacon>>,
}

impl Stepper {
    fn run(self, stop: &AtomicBool) {
        let mut drive = self.world.open_drive();
        let mut gps = self.world.open_gps();
        let mut compass = self.world.open_compass();
        let mut beacon = self.world.open_beacon();
        let started = Instant::now();
        let mut next = started;
        while !stop.load(Ordering::Relaxed) {
            let t = started.elapsed().as_secs_f64();
            let cmd = lock(&self.drive).drive_command();
            // A failing simulated drive (a scenario fault) moves nothing.
            let _ = drive.command(cmd, t);
            match gps.read(t) {
                Ok(Some(r)) => {
                    let mut g = lock(&self.gps);
                    g.silent = false;
                    g.report(r.valid.then_some(r.value));
                }
                Ok(None) => {}
                Err(_) => lock(&self.gps).silent = true,
            }
            match compass.read(t) {
                Ok(Some(r)) => lock(&self.compass).bearing_deg = Some(r.value.bearing_deg),
                Ok(None) => {}
                Err(_) => lock(&self.compass).bearing_deg = None,
            }
            if let Ok(Some(r)) = beacon.read(t) {
                if r.valid {
                    lock(&self.beacon).send_report(&r.value);
                }
            }
            next += STEP;
            match next.checked_duration_since(Instant::now()) {
                Some(wait) => std::thread::sleep(wait),
                // Late (a loaded machine): step from now on, without a burst.
                None => next = Instant::now(),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulators::test_support::{scratch, Client};
    use std::io::Read;
    use std::os::unix::net::UnixStream;

    fn repo(path: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
    }

    fn short_hil() -> Scenario {
        Scenario::load(&repo("scenarios/short_hil.toml")).expect("short_hil.toml")
    }

    /// A scripted "driver": RS-232 mode, then full speed ahead for `secs`
    /// at 10 Hz; the rover moves in the world, and the GPS and compass
    /// emulators report where it went.
    #[test]
    fn commands_over_the_pty_move_the_world_and_the_sensors_report_it() {
        let dir = scratch("rig");
        let rig = HilRig::start(short_hil(), 1, &dir).expect("rig");
        let mut drive = Client::open(rig.drive.link(), 9600);
        let mut gps = Client::open(rig.gps.link(), 4800);
        let mut compass = Client::open(rig.compass.link(), 9600);
        let start = rig.truth();
        assert_eq!(start.distance_m, 0.0);
        drive.send(&[b'\r'; 10]);
        drive.read_until(b"OK\r");
        // Full speed, a gentle left turn, resent at 10 Hz for 3 s.
        for _ in 0..30 {
            drive.send(b"!A7F\r!B10\r");
            drive.read_until(b"!B10\r+\r");
            std::thread::sleep(Duration::from_millis(100));
        }
        let moving = rig.truth();
        assert!(moving.distance_m > 2.0, "{moving:?}");
        assert!(
            moving.speed_mps > 1.0 && moving.turn_rate_rps > 0.0,
            "{moving:?}"
        );
        // The GPS says the rover is near its true position.
        let fix = loop {
            let line = gps.read_line();
            let f: Vec<&str> = line.split(',').collect();
            if f[0] == "$GPGGA" && f[6] == "1" {
                break f.iter().map(|s| s.to_string()).collect::<Vec<_>>();
            }
        };
        let lat = fix[2][..2].parse::<f64>().expect("deg")
            + fix[2][2..].parse::<f64>().expect("min") / 60.0;
        let lon = -(fix[4][..3].parse::<f64>().expect("deg")
            + fix[4][3..].parse::<f64>().expect("min") / 60.0);
        let p = rig
            .world
            .zone()
            .to_point(LatLon::new(lat, lon))
            .expect("in zone");
        let truth = rig.truth().rover;
        assert!(p.distance(truth) < 15.0, "gps {p:?} vs truth {truth:?}");
        // The compass board answers the world's bearing (noise 2 degrees).
        compass.send(b"C\r\n");
        let line = compass.read_line();
        let tenths: f64 = line[5..9].parse().expect("bearing");
        let truth_bearing = rover::geo::heading_to_bearing_deg(rig.truth().heading);
        let diff = (tenths / 10.0 - truth_bearing + 540.0).rem_euclid(360.0) - 180.0;
        assert!(diff.abs() < 10.0, "{line} vs {truth_bearing}");
        // Silence: the AX2550's watchdog stops the rover in the world.
        drive.read_until(b"W");
        let deadline = Instant::now() + Duration::from_secs(30);
        while rig.truth().speed_mps > 0.0 {
            assert!(
                Instant::now() < deadline,
                "timed out waiting for the rover to stop: {:?}",
                rig.truth()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        assert_eq!(
            rig.drive.device().drive_command(),
            rover::devices::DriveCommand::STOP
        );
        assert_eq!(rig.drive.device().watchdog_trips, 1);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn the_arm_board_moves_the_worlds_arm_and_the_beacon_reports_the_cansat() {
        let dir = scratch("rig-arm");
        let rig = HilRig::start(short_hil(), 1, &dir).expect("rig");
        let mut arm = Client::open(rig.arm.link(), 9600);
        let mut beacon = Client::open(rig.beacon.link(), 9600);
        arm.send(b"2");
        assert_eq!(arm.read_line(), "D");
        let mut seen = Vec::new();
        loop {
            arm.send(b"3");
            let s = arm.read_line();
            if seen.last() != Some(&s) {
                seen.push(s.clone());
            }
            if s == "DOWN" {
                break;
            }
        }
        assert_eq!(seen, ["MOVING", "DOWN"]);
        // The CanSat lies about 150 m away; its reports arrive as CSV.
        let line = beacon.read_line();
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f[0], TEAM, "{line}");
        let at = LatLon::new(f[3].parse().expect("lat"), f[4].parse().expect("lon"));
        let p = rig.world.zone().to_point(at).expect("zone");
        let truth = rig.truth();
        assert!(p.distance(truth.cansat) < 10.0, "{line}");
        assert!((truth.rover.distance(truth.cansat) - 150.0).abs() < 5.0);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn the_camera_stream_serves_the_worlds_frames() {
        let dir = scratch("rig-camera");
        let rig = HilRig::start(short_hil(), 1, &dir).expect("rig");
        let mut s = UnixStream::connect(rig.camera.path()).expect("connect");
        s.set_read_timeout(Some(Duration::from_secs(20)))
            .expect("timeout");
        let (w, h) = (
            rig.scenario.camera.width as usize,
            rig.scenario.camera.height as usize,
        );
        let mut frame = vec![0u8; w * h * 3];
        s.read_exact(&mut frame).expect("one frame");
        s.read_exact(&mut frame).expect("and the next");
        // The sky at the top, the lake bed at the bottom: a rendered scene.
        let mean = |rows: std::ops::Range<usize>| {
            let px = &frame[rows.start * w * 3..rows.end * w * 3];
            px.iter().map(|&v| f64::from(v)).sum::<f64>() / px.len() as f64
        };
        let (sky, ground) = (mean(0..20), mean(h - 100..h - 80));
        assert!((sky - ground).abs() > 5.0, "sky {sky}, ground {ground}");
        let cfg = rig.write_config(&repo("configs/all.toml")).expect("config");
        let text = std::fs::read_to_string(&cfg).expect("config");
        assert!(text.contains(&format!("port = \"{}\"", rig.camera.path().display())));
        let _ = std::fs::remove_dir_all(dir);
    }
}
