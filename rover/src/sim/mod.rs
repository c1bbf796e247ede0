//! The simulated world (Stage's role): a scenario's lake bed with the rover,
//! the falling CanSat, wind, obstacles, and simulated devices behind the same
//! traits as the real drivers. Everything is seeded and runs on a simulated
//! clock stepped by the caller, so one seed gives one run, byte for byte.
//!
//! `SimWorld` is a cheap handle on the shared state; each `open_*` gives a
//! device that advances the world to the `now` it is called with before
//! answering, so device answers depend only on simulated time.

mod arm;
mod basket;
mod beacon;
mod camera;
mod cansat;
mod compass;
mod drive;
mod faults;
pub mod field;
mod gps;
pub mod render;
mod rng;
mod rover_dynamics;
mod scenario;
mod sonar;
pub mod topdown;
pub mod vision_set;
mod wind;
mod world;

pub use arm::SimArm;
pub use basket::SimBasket;
pub use beacon::SimBeacon;
pub use camera::{CameraSetup, SimCamera};
pub use compass::SimCompass;
pub use drive::SimDrive;
pub use field::FieldParams;
pub use gps::SimGps;
pub use render::{render_scene, PixelRect, RenderTruth, Renderer, SceneSetup, TruthMask};
pub use scenario::{
    ArmInView, ArmParams, BeaconParams, CameraOptions, CameraParams, CansatParams, CompassParams,
    Fault, FaultDevice, FaultKind, FlagParams, GpsParams, ImageEdge, LightingParams, Obstacle,
    RoverParams, Scenario, ScenarioError, SonarParams, StartParams, WindParams,
};
pub use sonar::SimSonar;
pub use world::DT;

use crate::devices::{Arm, Beacon, Camera, Compass, Device, Drive, Gps, Robot, Sonar};
use crate::geo::{Point, UtmZone};
use serde::Serialize;
use std::sync::{Arc, Mutex, MutexGuard};
use world::WorldState;

/// What really happened, for tests, scoring and the console's "truth" layer.
/// The controller never sees this.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Truth {
    pub time_s: f64,
    pub rover: Point,
    /// Radians, 0 = East, counter-clockwise.
    pub heading: f64,
    pub speed_mps: f64,
    pub turn_rate_rps: f64,
    /// The motor controller's watchdog has stopped the rover (no command for too long).
    pub watchdog_stopped: bool,
    pub cansat: Point,
    pub cansat_alt_agl_m: f64,
    pub cansat_landed: bool,
    pub cansat_landed_at_s: Option<f64>,
    pub cansat_carried: bool,
    pub flag: Point,
    pub distance_m: f64,
    /// Times the rover ran into an obstacle.
    pub collisions: u32,
    /// Wind at this moment (east, north), m/s.
    pub wind_mps: (f64, f64),
    pub beacon_packets_sent: u32,
    pub beacon_packets_received: u32,
}

/// A handle on the simulated world; clones share it.
#[derive(Clone)]
pub struct SimWorld {
    state: Arc<Mutex<WorldState>>,
    /// The scenario's camera settings and the run's seed, for `open_camera`.
    camera: CameraSetup,
}

impl std::fmt::Debug for SimWorld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimWorld")
            .field("time_s", &self.lock().time())
            .finish()
    }
}

impl SimWorld {
    /// A world for `scenario` run with `seed` (usually `scenario.seed`), in
    /// `zone`, the mission map's UTM zone.
    pub fn new(scenario: &Scenario, seed: u64, zone: UtmZone) -> SimWorld {
        tracing::info!(target: "sim", scenario = %scenario.name, seed, "world created");
        // The field profile's per-seed draws (wind, sun, tilt, ...); the
        // nominal scenarios come back as written.
        let scenario = &field::drawn_for_seed(scenario, seed, zone);
        SimWorld {
            state: Arc::new(Mutex::new(WorldState::new(scenario, seed, zone))),
            camera: CameraSetup {
                camera: scenario.camera,
                lighting: scenario.lighting,
                options: scenario.camera_options,
                seed,
            },
        }
    }

    /// A poisoned lock only means a test panicked mid-step; the state is
    /// still the best there is.
    fn lock(&self) -> MutexGuard<'_, WorldState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Advances physics to mission time `t` in fixed `DT` steps; an earlier
    /// `t` than the world's time does nothing.
    pub fn step_to(&self, t: f64) {
        self.lock().advance_to(t);
    }

    /// The world's mission time (a multiple of `DT`).
    pub fn time(&self) -> f64 {
        self.lock().time()
    }

    pub fn zone(&self) -> UtmZone {
        self.lock().zone
    }

    pub fn open_drive(&self) -> Box<dyn Drive> {
        Box::new(SimDrive::new(self.clone()))
    }

    pub fn open_gps(&self) -> Box<dyn Gps> {
        Box::new(SimGps::new(self.clone()))
    }

    pub fn open_compass(&self) -> Box<dyn Compass> {
        Box::new(SimCompass::new(self.clone()))
    }

    pub fn open_beacon(&self) -> Box<dyn Beacon> {
        Box::new(SimBeacon::new(self.clone()))
    }

    pub fn open_sonar(&self) -> Box<dyn Sonar> {
        Box::new(SimSonar::new(self.clone()))
    }

    pub fn open_arm(&self) -> Box<dyn Arm> {
        Box::new(SimArm::new(self.clone()))
    }

    pub fn open_basket(&self) -> Box<dyn crate::devices::Basket> {
        Box::new(SimBasket::new(self.clone()))
    }

    /// The camera on the rover's mast. It renders only when captured, so
    /// opening it (or not) never changes the run.
    pub fn open_camera(&self) -> Box<dyn Camera> {
        Box::new(SimCamera::new(self.clone(), self.camera))
    }

    /// The scenario's camera, lighting and camera options with the run's seed.
    pub fn camera_setup(&self) -> CameraSetup {
        self.camera
    }

    /// What the team's pre-run calibration of the sample patch sees: a
    /// frame in the scenario's light without its mishaps (no shadow, no
    /// arm, no distractor), where the rover stands at the start. In the
    /// field profile the calibration may have been taken hours earlier,
    /// under another sun.
    pub fn calibration_scene(&self) -> SceneSetup {
        let setup = self.camera;
        let s = self.lock();
        let lighting = if s.field_on() {
            s.field.calibration_light(setup.lighting)
        } else {
            setup.lighting
        };
        SceneSetup {
            camera: setup.camera,
            lighting,
            rover: s.rover.position,
            heading: s.rover.heading,
            ..SceneSetup::default()
        }
    }

    /// A robot with the simulated drive, GPS, compass, beacon, sonar and
    /// arm, for tests. No basket, and no blobfinder: that is the vision
    /// pipeline over `open_camera` (`mission::open_sim_robot` builds it).
    pub fn open_robot(&self) -> Robot {
        Robot::default()
            .with(Device::Drive(self.open_drive()))
            .with(Device::Gps(self.open_gps()))
            .with(Device::Compass(self.open_compass()))
            .with(Device::Beacon(self.open_beacon()))
            .with(Device::Sonar(self.open_sonar()))
            .with(Device::Arm(self.open_arm()))
    }

    pub fn truth(&self) -> Truth {
        let s = self.lock();
        Truth {
            time_s: s.time(),
            rover: s.rover.position,
            heading: s.rover.heading,
            speed_mps: s.rover.speed,
            turn_rate_rps: s.rover.turn_rate,
            watchdog_stopped: s.rover.watchdog_tripped(s.time()),
            cansat: s.cansat.position,
            cansat_alt_agl_m: s.cansat.alt_agl_m,
            cansat_landed: s.cansat.landed,
            cansat_landed_at_s: s.cansat.landed_at_s,
            cansat_carried: s.cansat.carried,
            flag: s.flag,
            distance_m: s.rover.distance_m,
            collisions: s.rover.collisions,
            wind_mps: s.wind.velocity(),
            beacon_packets_sent: s.beacon.sent,
            beacon_packets_received: s.beacon.received,
        }
    }

    /// The rover's true positions so far, at least every 0.5 s or 1 m.
    pub fn rover_path(&self) -> Vec<Point> {
        self.lock().path.clone()
    }

    /// For tests: the CanSat jumps into (or out of) the rover's gripper.
    pub fn set_cansat_carried(&self, carried: bool) {
        let mut s = self.lock();
        if carried {
            let at = s.rover.position;
            s.cansat.carried = true;
            s.cansat.position = at;
            s.cansat.alt_agl_m = 0.0;
            s.cansat.landed = true;
            if s.cansat.landed_at_s.is_none() {
                s.cansat.landed_at_s = Some(s.time());
            }
        } else if s.cansat.carried {
            let at = s.arm.drop_point(s.rover.position, s.rover.heading);
            s.cansat.drop_at(at);
        }
        s.arm.gripping = false;
    }

    /// For tests and short-game scenarios: the CanSat lies landed at `at`.
    pub fn place_cansat(&self, at: Point) {
        let mut s = self.lock();
        s.arm.gripping = false;
        s.cansat.drop_at(at);
        if s.cansat.landed_at_s.is_none() {
            s.cansat.landed_at_s = Some(s.time());
        }
    }
}

#[cfg(test)]
pub(crate) mod test_support {
    use super::*;
    use std::path::Path;

    pub fn white_lake() -> Scenario {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/white_lake.toml");
        Scenario::load(&path).expect("white_lake.toml loads")
    }

    pub fn zone() -> UtmZone {
        UtmZone {
            number: 11,
            letter: 'S',
        }
    }

    pub fn world(seed: u64) -> SimWorld {
        SimWorld::new(&white_lake(), seed, zone())
    }
}

#[cfg(test)]
mod tests {
    use super::test_support::*;
    use super::*;
    use crate::devices::DriveCommand;

    /// Drives a fixed pattern and records everything devices report.
    fn scripted_run(seed: u64) -> (Truth, Vec<String>) {
        let w = world(seed);
        let mut robot = w.open_robot();
        let mut log = Vec::new();
        for k in 0..3000 {
            let now = k as f64 * 0.1;
            let turn = if (k / 50) % 2 == 0 { 0.3 } else { -0.5 };
            robot.command_drive(DriveCommand { speed: 0.8, turn }, now);
            let s = robot.sense(now);
            log.push(format!("{:?} {:?} {:?}", s.gps, s.compass, s.beacon));
        }
        (w.truth(), log)
    }

    #[test]
    fn same_seed_same_run_different_seed_different_run() {
        let (a, log_a) = scripted_run(7);
        let (b, log_b) = scripted_run(7);
        assert_eq!(a, b);
        assert_eq!(log_a, log_b);
        let (c, log_c) = scripted_run(8);
        assert_ne!(log_a, log_c);
        assert_ne!(a.cansat, c.cansat);
        // The rover's physics is noise-free: same commands, same path.
        assert_eq!(a.rover, c.rover);
    }

    #[test]
    fn changing_the_gps_rate_leaves_the_wind_alone() {
        let mut fast = white_lake();
        fast.gps.rate_hz = 5.0;
        let a = world(3);
        let b = SimWorld::new(&fast, 3, zone());
        a.step_to(400.0);
        b.step_to(400.0);
        assert_eq!(a.truth().wind_mps, b.truth().wind_mps);
        assert_eq!(a.truth().cansat, b.truth().cansat);
    }

    #[test]
    fn path_is_sampled_densely() {
        let w = world(1);
        let mut drive = w.open_drive();
        for k in 0..600 {
            let now = k as f64 * 0.1;
            drive
                .command(
                    DriveCommand {
                        speed: 1.0,
                        turn: 0.2,
                    },
                    now,
                )
                .expect("drive ok");
        }
        w.step_to(60.0);
        let path = w.rover_path();
        assert!(path.len() >= 120, "{} points", path.len());
        for pair in path.windows(2) {
            assert!(pair[0].distance(pair[1]) <= 1.0 + 4.5 * DT, "gap {pair:?}");
        }
        assert!(
            (w.truth().distance_m - 230.0).abs() < 30.0,
            "{}",
            w.truth().distance_m
        );
    }

    #[test]
    fn time_never_goes_back() {
        let w = world(1);
        w.step_to(10.0);
        w.step_to(5.0);
        assert!((w.time() - 10.0).abs() < 1e-9);
        w.step_to(10.011);
        assert!((w.time() - 10.0).abs() < 1e-9);
    }
}
