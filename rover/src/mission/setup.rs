//! One set-up for both worlds: the devices a configuration names, opened in
//! the simulated world (`setup_sim`) or through the hardware drivers
//! (`setup_hardware`), self-configuration from what opened, and the
//! controller; `MissionSetup` is everything the run loop needs.

use super::*;
use crate::controller::config::RoverConfig;
use crate::controller::self_config::{self, Resources};
use crate::controller::{Controller, MissionBrief};
use crate::devices::{Device, DeviceKind, Robot};
use crate::geo::{LatLon, Point, UtmZone};
use crate::planner::Map;
use crate::sim::{render_scene, Scenario, SimWorld};
use crate::vision::{sample_patch, CameraBlobfinder, SharedCameraBlobfinder, VisionError};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Opens the configured devices in the simulated world. A device whose
/// driver cannot provide it is reported and left out.
pub(super) fn open_sim_robot(world: &SimWorld, config: &RoverConfig) -> OpenedRobot {
    let mut robot = Robot::default();
    let mut camera = None;
    let mut problems = Vec::new();
    for (kind, entry) in &config.devices {
        if !entry.is_sim() {
            problems.push(format!(
                "{kind}: driver {:?} is not available in simulation",
                entry.driver
            ));
            continue;
        }
        match kind {
            DeviceKind::Drive => robot.install(Device::Drive(world.open_drive())),
            DeviceKind::Gps => robot.install(Device::Gps(world.open_gps())),
            DeviceKind::Compass => robot.install(Device::Compass(world.open_compass())),
            DeviceKind::Beacon => robot.install(Device::Beacon(world.open_beacon())),
            DeviceKind::Sonar => robot.install(Device::Sonar(world.open_sonar())),
            DeviceKind::Arm => robot.install(Device::Arm(world.open_arm())),
            DeviceKind::Basket => robot.install(Device::Basket(world.open_basket())),
            DeviceKind::Blobfinder => match sim_blobfinder(world, config) {
                Ok(b) => {
                    robot.install(Device::Blobfinder(Box::new(b.clone())));
                    camera = Some(b);
                }
                Err(e) => problems.push(format!("blobfinder: {e}")),
            },
        }
    }
    for p in &problems {
        tracing::warn!(target: "robot", problem = %p, "device not opened");
    }
    OpenedRobot {
        robot,
        camera,
        problems,
    }
}

/// The simulated camera behind the vision pipeline. Without a reference
/// calibration in the config, the team's pre-run calibration is simulated:
/// the patch is sampled from a frame rendered in the scenario's light
/// without its mishaps (no shadow, no arm, no distractor), where the rover
/// stands at the start: the patch turns with the rover, so the sun lights
/// it differently on other headings.
pub(super) fn sim_blobfinder(
    world: &SimWorld,
    config: &RoverConfig,
) -> Result<SharedCameraBlobfinder, VisionError> {
    let mut vision = config.vision.clone();
    if vision.reference.is_none() {
        let scene = world.calibration_scene();
        let (frame, _) = render_scene(&scene, 0, world.camera_setup().seed);
        let reference = sample_patch(&frame, &vision);
        tracing::info!(target: "vision", mean_r = reference.mean_r, mean_g = reference.mean_g, "calibrated the sample patch before the run");
        vision.reference = Some(reference);
    }
    Ok(SharedCameraBlobfinder::new(CameraBlobfinder::new(
        world.open_camera(),
        vision,
    )?))
}

/// What the team tells a real rover about the field (a simulated one gets
/// the same from its scenario).
#[derive(Debug, Clone)]
pub struct HardwareMission {
    pub map: Option<PathBuf>,
    pub flag: LatLon,
    pub ground_alt_m: f64,
    pub time_limit_s: f64,
    /// The bearing the team surveyed the rover facing, map degrees.
    pub start_bearing_deg: Option<f64>,
}

/// Opens the configured devices through their hardware drivers
/// (`crate::drivers`). A device that fails to open is reported and left
/// out; self-configuration goes on without it (thesis 3.2.3). Each opened
/// device runs on its own thread and reopens itself after a failure.
pub fn open_hardware_robot(config: &RoverConfig) -> OpenedRobot {
    let mut robot = Robot::default();
    let mut camera = None;
    let mut problems = Vec::new();
    for (kind, entry) in &config.devices {
        if entry.is_sim() {
            problems.push(format!(
                "{kind}: the sim driver needs a simulated world (use `comeback sim`)"
            ));
            continue;
        }
        match crate::drivers::open_device(*kind, entry, &config.vision) {
            Ok(opened) => {
                tracing::info!(target: "robot", device = %kind, driver = %entry.driver, port = %opened.description, "device opened");
                camera = opened.install(&mut robot).or(camera);
            }
            Err(e) => problems.push(format!("{kind}: {}", e.message)),
        }
    }
    for p in &problems {
        tracing::warn!(target: "robot", problem = %p, "device not opened");
    }
    OpenedRobot {
        robot,
        camera,
        problems,
    }
}

/// The devices opened for a run, and what could not be.
#[derive(Debug)]
pub struct OpenedRobot {
    pub robot: Robot,
    /// The camera blobfinder's run-loop handle, when the robot has one (the
    /// robot reads it through the other).
    pub camera: Option<SharedCameraBlobfinder>,
    pub problems: Vec<String>,
}

pub fn setup_hardware(
    mission: &HardwareMission,
    config: &RoverConfig,
) -> Result<MissionSetup, MissionError> {
    let map = match &mission.map {
        None => None,
        Some(path) => Some(Arc::new(
            Map::load(path).map_err(|e| MissionError::Input(e.to_string()))?,
        )),
    };
    let zone = match &map {
        Some(m) => m.zone,
        None => {
            UtmZone::of(mission.flag).map_err(|e| MissionError::Input(format!("--flag: {e}")))?
        }
    };
    let flag = zone
        .to_point(mission.flag)
        .map_err(|e| MissionError::Input(format!("--flag: {e}")))?;
    let field = Field {
        map_name: map_name_of(mission.map.as_deref()),
        map,
        zone,
        flag,
        ground_alt_m: mission.ground_alt_m,
        time_limit_s: mission.time_limit_s,
        seed: 0,
        start_bearing_deg: mission.start_bearing_deg,
    };
    Ok(assemble(config, field, open_hardware_robot(config), None))
}

/// Where a mission happens, as the set-up found it.
struct Field {
    map: Option<Arc<Map>>,
    map_name: Option<String>,
    zone: UtmZone,
    flag: Point,
    ground_alt_m: f64,
    time_limit_s: f64,
    seed: u64,
    start_bearing_deg: Option<f64>,
}

/// The map's API name: its file's stem.
fn map_name_of(path: Option<&Path>) -> Option<String> {
    path.and_then(|p| p.file_stem())
        .and_then(|s| s.to_str())
        .map(String::from)
}

/// The one tail of both set-ups: self-configuration from the devices that
/// opened (thesis 3.2.3), then the controller.
fn assemble(
    config: &RoverConfig,
    field: Field,
    opened: OpenedRobot,
    world: Option<SimWorld>,
) -> MissionSetup {
    let OpenedRobot {
        robot,
        camera,
        problems: open_problems,
    } = opened;
    let tasks = self_config::infer(&Resources {
        devices: robot.present().into_iter().collect(),
        requested: config.tasks.clone(),
        map_loaded: field.map.is_some(),
        flag_known: true,
    });
    let controller = Controller::new(
        config,
        tasks,
        MissionBrief {
            zone: field.zone,
            flag: Some(field.flag),
            ground_alt_m: field.ground_alt_m,
            map: field.map.clone(),
            map_name: field.map_name.clone(),
            seed: field.seed,
            time_limit_s: Some(field.time_limit_s),
            start_bearing_deg: field.start_bearing_deg,
        },
    );
    MissionSetup {
        world,
        estimated_path: Vec::new(),
        time_limit_s: field.time_limit_s,
        robot,
        camera,
        controller,
        map: field.map,
        zone: field.zone,
        seed: field.seed,
        open_problems,
        ground_alt_m: field.ground_alt_m,
        map_name: field.map_name,
        start_bearing_deg: field.start_bearing_deg,
    }
}

/// Everything a control loop needs, built from scenario + config.
pub struct MissionSetup {
    /// The simulated world, in simulation; none on a real rover.
    pub world: Option<SimWorld>,
    /// Where the rover believed it was, sampled like the sim's true path
    /// (the only record of the path a real rover has).
    pub estimated_path: Vec<Point>,
    pub time_limit_s: f64,
    pub robot: Robot,
    /// The camera blobfinder beside the robot: calibrated, watched and
    /// reported through this handle while the robot reads it.
    pub camera: Option<SharedCameraBlobfinder>,
    pub controller: Controller,
    pub map: Option<Arc<Map>>,
    pub zone: UtmZone,
    pub seed: u64,
    pub open_problems: Vec<String>,
    /// The field's elevation and the map's API name, for the run record.
    pub ground_alt_m: f64,
    pub map_name: Option<String>,
    /// The surveyed start bearing the controller checks the compass
    /// against, for the run record.
    pub start_bearing_deg: Option<f64>,
}

impl std::fmt::Debug for MissionSetup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MissionSetup")
            .field("seed", &self.seed)
            .finish_non_exhaustive()
    }
}

pub fn setup_sim(
    scenario: &Scenario,
    config: &RoverConfig,
    seed: u64,
) -> Result<MissionSetup, MissionError> {
    let map = load_scenario_map(scenario)?;
    let start = LatLon::new(scenario.start.lat, scenario.start.lon);
    let zone = match &map {
        Some(m) => m.zone,
        None => {
            UtmZone::of(start).map_err(|e| MissionError::Input(format!("scenario start: {e}")))?
        }
    };
    let flag = zone
        .to_point(LatLon::new(scenario.flag.lat, scenario.flag.lon))
        .map_err(|e| MissionError::Input(format!("scenario flag: {e}")))?;
    let world = SimWorld::new(scenario, seed, zone);
    let opened = open_sim_robot(&world, config);
    let field = Field {
        map_name: map_name_of(scenario.map.as_deref()),
        map,
        zone,
        flag,
        ground_alt_m: scenario.ground_alt_m,
        time_limit_s: scenario.time_limit_s,
        seed,
        start_bearing_deg: scenario
            .start
            .bearing_surveyed
            .then_some(scenario.start.bearing_deg),
    };
    Ok(assemble(config, field, opened, Some(world)))
}
