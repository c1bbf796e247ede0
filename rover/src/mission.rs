//! Running a whole simulated mission: the simulated world behind a `Robot`
//! built from a rover configuration, self-configuration, the control loop
//! on a stepped clock, the run log, and the summary a script reads.
//!
//! Headless runs go as fast as the CPU allows; `pace` makes the loop keep
//! to a multiple of real time for watching; a `Stepper` (tests) runs one
//! tick per grant.

use crate::controller::config::RoverConfig;
use crate::controller::outcome::{Outcome, Reason};
use crate::controller::self_config::{self, Resources, Tasks, Verification};
use crate::controller::telemetry::{SimTelemetry, Telemetry};
use crate::controller::{Controller, EndReason, Mission, Phase};
use crate::devices::{DeviceKind, Robot};
use crate::event::Event;
use crate::geo::{LatLon, Point, UtmZone};
use crate::planner::Map;
use crate::record::sink::McapSink;
use crate::record::tick::TickRecorder;
use crate::record::{MissionRecord, RecordOptions};
use crate::runlog::{new_run_dir, LogTap, MissionClock, RunLogLayer};
use crate::sim::{render_scene, Scenario, SimWorld};
use crate::stepper::Stepper;
use crate::tick_budget::{self, Stage};
use crate::vision::{
    sample_patch, Calibration, CalibrationOutcome, CalibrationState, CameraBlobfinder,
    SharedCameraBlobfinder, VisionError, VisionView,
};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tracing_subscriber::layer::SubscriberExt;

/// Bad input to a mission: names the file and what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    #[error("{0}")]
    Input(String),
    #[error("run directory {path}: {source}")]
    RunDir {
        path: String,
        source: std::io::Error,
    },
}

#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Overrides the scenario's seed.
    pub seed: Option<u64>,
    pub runs_dir: PathBuf,
    /// Most detailed level written to the run log.
    pub log_level: tracing::Level,
    /// Keep to `pace` times real time (None: as fast as possible).
    pub pace: Option<f64>,
    /// Hold the rover until the ground station sends `start`.
    pub wait_for_start: bool,
    /// A stepped clock (tests): each tick waits for the stepper's grant,
    /// `pace` is ignored and no tick counts as an overrun.
    pub stepper: Option<Stepper>,
    /// How the run record (`run.mcap`) is written.
    pub record: RecordOptions,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            seed: None,
            runs_dir: PathBuf::from("runs"),
            log_level: tracing::Level::DEBUG,
            pace: None,
            wait_for_start: false,
            stepper: None,
            record: RecordOptions::default(),
        }
    }
}

/// The one-line result of a run (`comeback sim --headless --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub run_id: String,
    pub seed: u64,
    /// `success`, `returned_without_cansat`, `stranded`, `aborted` or `estop`.
    pub outcome: Outcome,
    /// Why (`completed`, `camera_lost`, `pickup_failed`, `time_limit`, ...).
    pub reason: Reason,
    /// Where a stranded rover stopped, [lat, lon] (its own estimate).
    pub stranded_at: Option<[f64; 2]>,
    pub mission_time_s: f64,
    pub wall_time_s: f64,
    /// True distance from the rover's final position to the flag.
    pub stop_distance_to_flag_m: Option<f64>,
    pub distance_travelled_m: f64,
    /// The rover's true path, segment by segment, touched a blocked cell.
    pub entered_no_go: bool,
    /// The controller's belief.
    pub cansat_acquired: bool,
    /// The CanSat is in the basket at the end: the world's truth in
    /// simulation; on a real rover, a pickup a sensor confirmed.
    pub cansat_in_basket: bool,
    /// Arm cycles the controller started.
    pub pickup_attempts: u32,
    pub phases: Vec<Phase>,
    pub ticks: u64,
    /// Ticks that took longer than their period (paced runs only).
    pub tick_overruns: u64,
    /// Ticks on which the fence guard overrode the command.
    pub fence_interventions: u64,
}

/// Loads a scenario's map, when it names one.
pub fn load_scenario_map(scenario: &Scenario) -> Result<Option<Arc<Map>>, MissionError> {
    match &scenario.map {
        None => Ok(None),
        Some(path) => Map::load(path)
            .map(|m| Some(Arc::new(m)))
            .map_err(|e| MissionError::Input(e.to_string())),
    }
}

/// Opens the configured devices in the simulated world. A device whose
/// driver cannot provide it is reported and left out.
fn open_sim_robot(world: &SimWorld, config: &RoverConfig) -> OpenedRobot {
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
            DeviceKind::Drive => robot.drive = Some(world.open_drive()),
            DeviceKind::Gps => robot.gps = Some(world.open_gps()),
            DeviceKind::Compass => robot.compass = Some(world.open_compass()),
            DeviceKind::Beacon => robot.beacon = Some(world.open_beacon()),
            DeviceKind::Sonar => robot.sonar = Some(world.open_sonar()),
            DeviceKind::Arm => robot.arm = Some(world.open_arm()),
            DeviceKind::Basket => robot.basket = Some(world.open_basket()),
            DeviceKind::Blobfinder => match sim_blobfinder(world, config) {
                Ok(b) => {
                    robot.blobfinder = Some(Box::new(b.clone()));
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
fn sim_blobfinder(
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
    let OpenedRobot {
        robot,
        camera,
        problems: open_problems,
    } = open_hardware_robot(config);
    let tasks = self_config::infer(&Resources {
        devices: robot.present().into_iter().collect(),
        requested: config.tasks.clone(),
        map_loaded: map.is_some(),
        flag_known: true,
    });
    let map_name = mission
        .map
        .as_ref()
        .and_then(|p| p.file_stem())
        .and_then(|s| s.to_str())
        .map(String::from);
    let controller = Controller::new(
        config,
        tasks,
        Mission {
            zone,
            flag: Some(flag),
            ground_alt_m: mission.ground_alt_m,
            map: map.clone(),
            map_name: map_name.clone(),
            seed: 0,
            time_limit_s: Some(mission.time_limit_s),
        },
    );
    Ok(MissionSetup {
        world: None,
        estimated_path: Vec::new(),
        time_limit_s: mission.time_limit_s,
        robot,
        camera,
        controller,
        map,
        zone,
        seed: 0,
        open_problems,
        ground_alt_m: mission.ground_alt_m,
        map_name,
    })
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
    let map_name = scenario
        .map
        .as_ref()
        .and_then(|p| p.file_stem())
        .and_then(|s| s.to_str())
        .map(String::from);
    let OpenedRobot {
        robot,
        camera,
        problems: open_problems,
    } = open_sim_robot(&world, config);
    let tasks: Tasks = self_config::infer(&Resources {
        devices: robot.present().into_iter().collect(),
        requested: config.tasks.clone(),
        map_loaded: map.is_some(),
        flag_known: true,
    });
    let controller = Controller::new(
        config,
        tasks,
        Mission {
            zone,
            flag: Some(flag),
            ground_alt_m: scenario.ground_alt_m,
            map: map.clone(),
            map_name: map_name.clone(),
            seed,
            time_limit_s: Some(scenario.time_limit_s),
        },
    );
    Ok(MissionSetup {
        world: Some(world),
        estimated_path: Vec::new(),
        time_limit_s: scenario.time_limit_s,
        robot,
        camera,
        controller,
        map,
        zone,
        seed,
        open_problems,
        ground_alt_m: scenario.ground_alt_m,
        map_name,
    })
}

/// What the ground station may ask of a running mission. Commands are
/// drained at the top of each tick; the loop never waits for them.
#[derive(Clone)]
pub enum MissionCommand {
    Start,
    Pause,
    Resume,
    Abort,
    Estop,
    EstopClear,
    /// The operator's words, for the run log.
    Note(String),
    /// A new no-go map to plan on from the next tick (name as in the API).
    SetMap(Arc<Map>, String),
    /// New blobfinder settings from the next frame on; `id` comes back in
    /// the published `CalibrationState` with the outcome, `profile` names
    /// the profile they came from.
    SetCalibration {
        id: u64,
        calibration: Box<Calibration>,
        profile: Option<String>,
    },
}

impl MissionCommand {
    /// Its name in the run log (the API's command names).
    pub fn name(&self) -> &'static str {
        match self {
            MissionCommand::Start => "start",
            MissionCommand::Pause => "pause",
            MissionCommand::Resume => "resume",
            MissionCommand::Abort => "abort",
            MissionCommand::Estop => "estop",
            MissionCommand::EstopClear => "estop_clear",
            MissionCommand::Note(_) => "note",
            MissionCommand::SetMap(..) => "set_map",
            MissionCommand::SetCalibration { .. } => "set_calibration",
        }
    }
}

impl std::fmt::Debug for MissionCommand {
    /// Short forms for the log: a map is named, not dumped.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MissionCommand::Start => f.write_str("Start"),
            MissionCommand::Pause => f.write_str("Pause"),
            MissionCommand::Resume => f.write_str("Resume"),
            MissionCommand::Abort => f.write_str("Abort"),
            MissionCommand::Estop => f.write_str("Estop"),
            MissionCommand::EstopClear => f.write_str("EstopClear"),
            MissionCommand::Note(n) => write!(f, "Note({n:?})"),
            MissionCommand::SetMap(m, name) => write!(f, "SetMap({name} v{})", m.version),
            MissionCommand::SetCalibration { id, profile, .. } => match profile {
                Some(p) => write!(f, "SetCalibration(#{id} profile {p})"),
                None => write!(f, "SetCalibration(#{id})"),
            },
        }
    }
}

/// The loop's window onto whoever watches it (the HTTP server). The
/// default does nothing, which is what a headless run wants.
pub trait MissionHooks {
    /// The run's id and log path, once known.
    fn run_started(&mut self, _run_id: &str, _log_path: &Path) {}
    /// Commands that arrived since the last tick.
    fn commands(&mut self) -> Vec<MissionCommand> {
        Vec::new()
    }
    /// Whether anyone looks at telemetry (building it costs a little).
    fn wants_telemetry(&self) -> bool {
        false
    }
    fn publish(&mut self, _telemetry: Telemetry) {}
    /// Each run-log record, as written to the log.
    fn log_tap(&self) -> Option<LogTap> {
        None
    }
    fn finished(&mut self, _summary: &Summary) {}
    /// In simulation, the rover's true path (mission frame) at the end.
    fn sim_track(&mut self, _path: &[Point]) {}
    /// The devices found and the self-configuration decisions.
    fn configured(&mut self, _config: &ConfigReport) {}
    /// Whether someone watches the camera (the calibration page). The loop
    /// then reads the camera even when the controller does not need it, at
    /// most `VIEW_FPS` times a wall-clock second, and hands each processed
    /// frame to `publish_frame`.
    fn wants_frames(&self) -> bool {
        false
    }
    /// One processed frame for the watchers. Must not block.
    fn publish_frame(&mut self, _view: VisionView) {}
    /// The blobfinder's calibration: at the start and after every
    /// `SetCalibration` (with its outcome). Only for a camera blobfinder.
    fn calibration(&mut self, _state: &CalibrationState) {}
}

/// The most frames a second the loop captures for watchers alone (the
/// frames API serves at most 15 a second to any client).
pub const VIEW_FPS: f64 = 15.0;

/// What `/api/config` shows: the devices the rover opened and what
/// self-configuration made of them.
#[derive(Debug, Clone, Serialize)]
pub struct ConfigReport {
    pub config_name: String,
    pub devices: Vec<crate::devices::DeviceKind>,
    pub problems: Vec<String>,
    pub tasks: Tasks,
}

/// A headless run: nobody watches.
#[derive(Debug, Default)]
pub struct Headless;

impl MissionHooks for Headless {}

/// Runs a simulated mission to its end, writing `runs/<run_id>/log.jsonl`.
pub fn run_sim(
    scenario: &Scenario,
    config: &RoverConfig,
    opts: &SimOptions,
) -> Result<Summary, MissionError> {
    run_sim_with(scenario, config, opts, &mut Headless)
}

/// Like `run_sim`, reporting to and taking commands from `hooks`.
pub fn run_sim_with(
    scenario: &Scenario,
    config: &RoverConfig,
    opts: &SimOptions,
    hooks: &mut dyn MissionHooks,
) -> Result<Summary, MissionError> {
    let seed = opts.seed.unwrap_or(scenario.seed);
    run_mission_with(&scenario.name, seed, config, opts, hooks, || {
        setup_sim(scenario, config, seed)
    })
}

/// Runs a mission on the rover's real devices, in real time.
pub fn run_hardware_with(
    mission: &HardwareMission,
    config: &RoverConfig,
    opts: &SimOptions,
    hooks: &mut dyn MissionHooks,
) -> Result<Summary, MissionError> {
    let opts = SimOptions {
        pace: Some(1.0),
        ..opts.clone()
    };
    run_mission_with(&config.name, 0, config, &opts, hooks, || {
        setup_hardware(mission, config)
    })
}

/// The run directory and log around one mission's loop.
fn run_mission_with(
    label: &str,
    seed: u64,
    config: &RoverConfig,
    opts: &SimOptions,
    hooks: &mut dyn MissionHooks,
    setup: impl FnOnce() -> Result<MissionSetup, MissionError>,
) -> Result<Summary, MissionError> {
    let (run_id, dir) =
        new_run_dir(&opts.runs_dir, label, seed).map_err(|source| MissionError::RunDir {
            path: opts.runs_dir.display().to_string(),
            source,
        })?;
    let clock = MissionClock::default();
    let log_path = dir.join("log.jsonl");
    let start_unix_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    let mcap_path = dir.join("run.mcap");
    let sink = match opts.record.enabled {
        true => Some(
            McapSink::create(&mcap_path, start_unix_ns, opts.record.clone()).map_err(|source| {
                MissionError::RunDir {
                    path: mcap_path.display().to_string(),
                    source,
                }
            })?,
        ),
        false => None,
    };
    let recording = sink.is_some();
    let sink = sink.map(|s| Box::new(s) as Box<dyn crate::runlog::SideFile>);
    let mut layer = RunLogLayer::create_with_record(&log_path, sink, clock.clone(), opts.log_level)
        .map_err(|source| MissionError::RunDir {
            path: log_path.display().to_string(),
            source,
        })?;
    let mut recorder = TickRecorder::new(
        recording.then(|| layer.recorder()),
        opts.record.frame_rate_hz,
    );
    if let Some(tap) = hooks.log_tap() {
        layer = layer.with_tap(tap);
    }
    hooks.run_started(&run_id, &log_path);
    let subscriber = tracing_subscriber::registry().with(layer.clone());
    let result = tracing::subscriber::with_default(subscriber, || {
        tracing::info!(target: "mission", event = Event::RunStarted.name(), run_id = %run_id, seed, label, config = %config.name, "run starts");
        let setup = setup()?;
        recorder.start(
            MissionRecord {
                run_id: run_id.clone(),
                label: label.to_string(),
                seed,
                config_name: config.name.clone(),
                kind: if setup.world.is_some() {
                    "sim"
                } else {
                    "hardware"
                }
                .into(),
                zone: setup.zone,
                flag: setup.controller.flag(),
                ground_alt_m: setup.ground_alt_m,
                map_name: setup.map_name.clone(),
                devices: setup.robot.present(),
                tick_hz: config.controller.tick_hz,
                time_limit_s: Some(setup.time_limit_s),
                start_unix_ns,
            },
            config,
            setup.map.as_deref(),
        );
        Ok(run_loop(
            setup,
            config,
            opts,
            &clock,
            run_id.clone(),
            hooks,
            &mut recorder,
        ))
    });
    if let Ok(summary) = &result {
        recorder.summary(serde_json::to_value(summary).unwrap_or_default());
    }
    if let Some(e) = layer.close_record() {
        tracing::error!(target: "mission", error = %e, path = %mcap_path.display(), "the run record is incomplete");
    }
    layer.flush();
    if let Some(stepper) = &opts.stepper {
        stepper.finish(result.as_ref().ok().map(|s| s.ticks));
    }
    if let Ok(summary) = &result {
        if let Ok(text) = serde_json::to_string_pretty(summary) {
            let _ = crate::atomic_write::write_atomic(
                &dir.join("summary.json"),
                (text + "\n").as_bytes(),
            );
        }
        hooks.finished(summary);
    }
    result
}

/// The mission's own state, as the ground station sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LoopState {
    WaitingForStart,
    Running,
    Paused,
}

fn run_loop(
    mut s: MissionSetup,
    config: &RoverConfig,
    opts: &SimOptions,
    clock: &MissionClock,
    run_id: String,
    hooks: &mut dyn MissionHooks,
    recorder: &mut TickRecorder,
) -> Summary {
    hooks.configured(&ConfigReport {
        config_name: config.name.clone(),
        devices: s.robot.present(),
        problems: s.open_problems.clone(),
        tasks: s.controller.tasks().clone(),
    });
    if let Some(camera) = &s.camera {
        hooks.calibration(&camera.lock().calibration_state());
    }
    // Wall time of the last capture made for watchers only.
    let mut last_view_capture: Option<Instant> = None;
    let wall_start = Instant::now();
    let dt = 1.0 / config.controller.tick_hz;
    let mut ticks: u64 = 0;
    let mut overruns: u64 = 0;
    let mut last_tick_ms = 0.0;
    let mut state = if opts.wait_for_start {
        LoopState::WaitingForStart
    } else {
        LoopState::Running
    };
    let mut aborted = false;
    // A stepped loop keeps no pace: its ticks wait for the test instead.
    let pace = opts.pace.filter(|_| opts.stepper.is_none());
    let watchdog = start_watchdog(&mut s);
    // The E-STOP as commanded: latched, it keeps Resume from applying.
    let mut estop = false;
    // log.jsonl gets the position once a mission second.
    let position_every = (config.controller.tick_hz.round() as u64).max(1);
    let reason = loop {
        if let Some(stepper) = &opts.stepper {
            stepper.await_tick(ticks);
        }
        let now = ticks as f64 * dt;
        clock.set(now);
        if let Some(pace) = pace {
            let due = Duration::from_secs_f64(now / pace);
            if let Some(wait) = due.checked_sub(wall_start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        let tick_start = Instant::now();
        for cmd in hooks.commands() {
            tracing::info!(target: "mission", command = cmd.name(), "command from the ground station");
            match cmd {
                MissionCommand::Start if state == LoopState::WaitingForStart => {
                    state = LoopState::Running
                }
                MissionCommand::Pause if state == LoopState::Running => state = LoopState::Paused,
                MissionCommand::Resume if state == LoopState::Paused && !estop => {
                    state = LoopState::Running
                }
                MissionCommand::Abort => aborted = true,
                MissionCommand::Estop => {
                    estop = true;
                    recorder.estop(true);
                    s.controller.set_estop(true)
                }
                MissionCommand::EstopClear => {
                    estop = false;
                    recorder.estop(false);
                    s.controller.set_estop(false);
                    // Clearing never restarts motion: Resume does.
                    if state == LoopState::Running {
                        state = LoopState::Paused;
                        tracing::warn!(target: "mission", "E-STOP cleared — Resume to drive");
                    }
                }
                MissionCommand::Note(note) => {
                    tracing::info!(target: "mission", note = %note, "operator note")
                }
                // The summary's no-go check stays on the map the run began
                // with: the path before the swap was planned on it.
                MissionCommand::SetMap(map, name) => {
                    recorder.map(ticks, now, &map, &name);
                    s.controller.set_map(map, name)
                }
                MissionCommand::SetCalibration {
                    id,
                    calibration,
                    profile,
                } => set_calibration(s.camera.as_ref(), hooks, id, &calibration, profile),
                other => {
                    tracing::info!(target: "mission", command = other.name(), "command does not apply now")
                }
            }
        }
        s.controller.set_hold(state != LoopState::Running);
        if aborted {
            s.controller.abort();
        }
        tick_budget::time(Stage::Sense, || {
            if let Some(world) = &s.world {
                world.step_to(now);
            }
        });
        let watching = hooks.wants_frames() && s.camera.is_some();
        let view_due = watching
            && last_view_capture.is_none_or(|t| t.elapsed().as_secs_f64() >= 1.0 / VIEW_FPS);
        s.robot.watch_blobfinder(view_due);
        if view_due {
            last_view_capture = Some(Instant::now());
        }
        let keep_frame = recorder.frame_due(now);
        if let Some(camera) = &s.camera {
            let mut camera = camera.lock();
            camera.set_watched(watching);
            camera.keep_frame(keep_frame);
        }
        let sensors = tick_budget::time(Stage::Sense, || s.robot.sense(now));
        if let Some(camera) = &s.camera {
            let mut camera = camera.lock();
            // Only frames the controller read go into the record.
            if let Some(frame) = camera.take_kept_frame() {
                if sensors.blobs.is_some() {
                    recorder.frame(now, frame);
                }
            }
            if let Some(view) = camera.take_view() {
                hooks.publish_frame(view);
            }
        }
        let health = s.robot.health(now);
        let hold = state != LoopState::Running;
        let out = tick_budget::time(Stage::Behaviours, || s.controller.tick(&sensors, &health));
        s.robot.drive(out.drive, now);
        if let Some(cmd) = out.arm {
            s.robot.arm(cmd, now);
        }
        s.robot.want_blobfinder(out.wants_camera);
        if let Some(dog) = &watchdog {
            dog.tick_done(now);
        }
        let tick = ticks;
        ticks += 1;
        let log_position_now = tick.is_multiple_of(position_every);
        if hooks.wants_telemetry() || recorder.active() || log_position_now {
            let _stage = tick_budget::enter(Stage::Telemetry);
            let mut t = s.controller.telemetry(health.clone());
            t.mission_state = match (state, out.end) {
                (_, Some(_)) => t.mission_state,
                (LoopState::WaitingForStart, _) => "ready".into(),
                (LoopState::Paused, _) => "paused".into(),
                (LoopState::Running, _) => t.mission_state,
            };
            t.tick_overruns = overruns;
            t.last_tick_ms = last_tick_ms;
            t.sim = s.world.as_ref().map(|w| sim_telemetry(w, s.zone));
            t.vision = s.camera.as_ref().map(|c| c.lock().telemetry(now));
            t.published_unix_ms = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64() * 1e3);
            if log_position_now {
                log_position(&t, &sensors);
            }
            if hooks.wants_telemetry() {
                hooks.publish(t.clone());
            }
            recorder.tick(tick, &sensors, &health, hold, aborted, &out, t);
        }
        tick_budget::end_tick();
        last_tick_ms = tick_start.elapsed().as_secs_f64() * 1e3;
        if let Some(pace) = pace {
            if tick_start.elapsed().as_secs_f64() > dt / pace {
                overruns += 1;
                tracing::warn!(target: "mission", overruns, took_ms = tick_start.elapsed().as_secs_f64() * 1e3, "tick overran its period");
            }
        }
        if let Some(reason) = out.end {
            break reason;
        }
        // A real rover's only record of its path (the sim has the truth).
        if let Some(pose) = s.controller.pose().filter(|_| s.world.is_none()) {
            let moved = s
                .estimated_path
                .last()
                .is_none_or(|p| p.distance(pose.position) >= 1.0);
            if moved || ticks.is_multiple_of(5) {
                s.estimated_path.push(pose.position);
            }
        }
        if now >= s.time_limit_s {
            tracing::warn!(target: "mission", limit_s = s.time_limit_s, "time limit reached");
            break EndReason::Timeout;
        }
    };
    let mission_time_s = ticks.saturating_sub(1) as f64 * dt;
    s.robot
        .drive(crate::devices::DriveCommand::STOP, mission_time_s);
    let end = match s.world.clone() {
        Some(world) => {
            let end = sim_end(&mut s, world.clone(), mission_time_s);
            hooks.sim_track(&world.rover_path());
            end
        }
        None => estimated_end(&s),
    };
    // A rover that can drive up and pick up must really hold the CanSat;
    // partial missions (no arm, no drive) succeed by completing their task.
    let tasks = s.controller.tasks();
    let truth_required = tasks.pickup_with_arm && tasks.short_game;
    let mut verdict = crate::controller::verdict_of(reason, s.controller.given_up());
    if verdict.outcome == Outcome::Success && truth_required && !end.cansat_in_basket {
        tracing::warn!(target: "mission", "the controller finished but the CanSat is not in the basket");
        verdict.outcome = Outcome::ReturnedWithoutCansat;
        verdict.reason = Reason::CansatNotAboard;
    }
    tracing::info!(target: "mission", event = crate::event::Event::MissionOutcome.name(), outcome = verdict.outcome.name(), reason = verdict.reason.name(), "outcome");
    let stranded_at = (verdict.outcome == Outcome::Stranded)
        .then(|| s.controller.last_position())
        .flatten()
        .and_then(|p| s.zone.to_lat_lon(p).ok())
        .map(|l| [l.lat, l.lon]);
    let summary = Summary {
        run_id,
        seed: s.seed,
        outcome: verdict.outcome,
        reason: verdict.reason,
        stranded_at,
        mission_time_s,
        wall_time_s: wall_start.elapsed().as_secs_f64(),
        stop_distance_to_flag_m: end.stop_distance_to_flag_m,
        distance_travelled_m: end.distance_travelled_m,
        entered_no_go: end.entered_no_go,
        cansat_acquired: s.controller.cansat_acquired(),
        cansat_in_basket: end.cansat_in_basket,
        pickup_attempts: s.controller.pickup_attempts(),
        phases: s.controller.phases().to_vec(),
        ticks,
        tick_overruns: overruns,
        fence_interventions: s.controller.fence_interventions(),
    };
    tracing::info!(
        target: "mission",
        event = Event::RunEnded.name(),
        outcome = summary.outcome.name(),
        reason = summary.reason.name(),
        mission_time_s = summary.mission_time_s,
        distance_travelled_m = summary.distance_travelled_m,
        stop_distance_to_flag_m = summary.stop_distance_to_flag_m,
        cansat_in_basket = summary.cansat_in_basket,
        pickup_attempts = summary.pickup_attempts,
        ticks = summary.ticks,
        tick_overruns = summary.tick_overruns,
        "run ends"
    );
    summary
}

/// A real rover's drive goes behind the control-loop watchdog (see
/// [`crate::watchdog`]); a simulated one does not (its world steps in
/// mission time, and a stop from another thread would make runs differ).
fn start_watchdog(s: &mut MissionSetup) -> Option<Arc<crate::watchdog::TickWatchdog>> {
    use crate::watchdog::{SystemClock, TickWatchdog};
    if s.world.is_some() {
        return None;
    }
    let drive = s.robot.drive.take()?;
    let (dog, watched) = TickWatchdog::new(drive, Arc::new(SystemClock::default()));
    s.robot.drive = Some(Box::new(watched));
    if let Err(e) = TickWatchdog::spawn(&dog) {
        tracing::error!(target: "mission", error = %e, "cannot start the control-loop watchdog");
    }
    Some(dog)
}

/// The run log's position record: the estimate, the raw GPS fix and the
/// bearing, so the track can be rebuilt from log.jsonl alone.
fn log_position(t: &Telemetry, sensors: &crate::devices::Sensors) {
    let rover = t.rover.as_ref();
    let gps = t.devices.iter().find(|d| d.kind == DeviceKind::Gps);
    let fix = sensors.gps.as_ref();
    tracing::debug!(
        target: "mission",
        gps_lat = fix.map(|f| f.value.position.lat),
        gps_lon = fix.map(|f| f.value.position.lon),
        gps_alt_m = fix.map(|f| f.value.alt_m),
        gps_valid = fix.map(|f| f.valid),
        lat = rover.map(|r| r.lat),
        lon = rover.map(|r| r.lon),
        bearing_deg = rover.map(|r| r.bearing_deg),
        speed_mps = rover.map(|r| r.speed_mps),
        behavior = t.active_behavior,
        gps_status = gps.map(|g| match g.status {
            crate::devices::DeviceStatus::Ok => "ok",
            crate::devices::DeviceStatus::Stale => "stale",
            crate::devices::DeviceStatus::Failed => "failed",
            crate::devices::DeviceStatus::Absent => "absent",
        }),
        beacon = %t.beacon.state,
        "position"
    );
}

/// Applies a calibration to the camera blobfinder and reports the outcome.
fn set_calibration(
    camera: Option<&SharedCameraBlobfinder>,
    hooks: &mut dyn MissionHooks,
    id: u64,
    calibration: &Calibration,
    profile: Option<String>,
) {
    let Some(mut camera) = camera.map(SharedCameraBlobfinder::lock) else {
        tracing::error!(target: "vision", id, "calibration refused: this rover has no camera blobfinder");
        return;
    };
    let error = camera
        .apply_calibration(calibration, profile)
        .err()
        .inspect(|e| tracing::error!(target: "vision", id, error = %e, "calibration refused"));
    let mut state = camera.calibration_state();
    state.last_outcome = Some(CalibrationOutcome { id, error });
    hooks.calibration(&state);
}

/// How the mission ended, as far as it can be known.
struct EndState {
    stop_distance_to_flag_m: Option<f64>,
    distance_travelled_m: f64,
    entered_no_go: bool,
    cansat_in_basket: bool,
}

/// In simulation: the world's truth, once the rover has come to rest.
fn sim_end(s: &mut MissionSetup, world: SimWorld, mission_time_s: f64) -> EndState {
    for k in 1..=30 {
        let t = mission_time_s + f64::from(k) * 0.1;
        world.step_to(t);
        s.robot.drive(crate::devices::DriveCommand::STOP, t);
    }
    let truth = world.truth();
    if let Some(pose) = s.controller.pose() {
        tracing::info!(
            target: "mission",
            localization_error_m = pose.position.distance(truth.rover),
            estimated_to_flag_m = pose.position.distance(truth.flag),
            "final position: estimate vs truth"
        );
    }
    EndState {
        stop_distance_to_flag_m: Some(truth.rover.distance(truth.flag)),
        distance_travelled_m: truth.distance_m,
        entered_no_go: s
            .map
            .as_ref()
            .is_some_and(|m| path_enters_no_go(m, &world.rover_path())),
        cansat_in_basket: truth.cansat_carried,
    }
}

/// On a real rover: what its own estimates say. The CanSat counts as in
/// the basket when the controller believes it acquired and a sensor
/// confirmed the pickup: the basket sensor, or without one the camera no
/// longer seeing the parachute where it lay (thesis 4.2); a blind arm
/// cycle alone is not enough.
fn estimated_end(s: &MissionSetup) -> EndState {
    let path = &s.estimated_path;
    let flag = s
        .controller
        .pose()
        .zip(s.controller.flag())
        .map(|(p, f)| p.position.distance(f));
    EndState {
        stop_distance_to_flag_m: flag,
        distance_travelled_m: path.windows(2).fold(0.0, |d, w| d + w[0].distance(w[1])),
        entered_no_go: s.map.as_ref().is_some_and(|m| path_enters_no_go(m, path)),
        cansat_in_basket: s.controller.cansat_acquired()
            && matches!(
                s.controller.tasks().verification,
                Verification::Basket | Verification::Camera
            ),
    }
}

/// The simulator's truth, for the console's "show the real CanSat" toggle.
fn sim_telemetry(world: &SimWorld, zone: UtmZone) -> SimTelemetry {
    let truth = world.truth();
    let ll = |p: Point| zone.to_lat_lon(p).ok().map(|l| [l.lat, l.lon]);
    SimTelemetry {
        rover: ll(truth.rover),
        cansat: ll(truth.cansat),
        cansat_alt_agl_m: truth.cansat_alt_agl_m,
        cansat_landed: truth.cansat_landed,
        cansat_in_basket: truth.cansat_carried,
    }
}

/// Whether a path, checked segment by segment, touches a blocked cell.
pub fn path_enters_no_go(map: &Map, path: &[Point]) -> bool {
    path.windows(2)
        .any(|w| map.segment_crosses_blocked(w[0], w[1]))
}

/// Loads scenario and config, naming the file in any error.
pub fn load_inputs(
    scenario: &Path,
    config: &Path,
) -> Result<(Scenario, RoverConfig), MissionError> {
    let sc = Scenario::load(scenario).map_err(|e| MissionError::Input(e.to_string()))?;
    let cfg = RoverConfig::load(config).map_err(|e| MissionError::Input(e.to_string()))?;
    Ok((sc, cfg))
}
