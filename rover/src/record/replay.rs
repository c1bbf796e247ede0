//! Replay into the controller ("what if"): a recorded run's readings fed
//! tick by tick through a fresh controller built from any config. The
//! readings come from a `ReplayRobot`, a `Robot` whose devices implement
//! the same traits as the simulated and real ones and answer with what the
//! recorded devices answered, so the blobfinder is read only when the new
//! controller asks for it. The decisions are compared with the recorded
//! ones: with the recorded config they are the same, tick for tick.

use super::reader::RunRecord;
use super::{Control, TickDecision, TickInput};
use crate::controller::config::RoverConfig;
use crate::controller::self_config::{self, Resources};
use crate::controller::{Controller, MissionBrief};
use crate::devices::{
    Arm, ArmCommand, ArmPosition, Basket, Beacon, BeaconReport, BlobFrame, Blobfinder, Compass,
    CompassReading, Device, DeviceError, DeviceHealth, DeviceKind, Drive, DriveCommand, Gps,
    GpsFix, MissionTime, Reading, Robot, Sensors, Sonar, SonarScan,
};
use crate::planner::Map;
use serde::Serialize;
use std::sync::{Arc, Mutex};

/// The recorded tick being replayed, shared by the replay devices.
type Current = Arc<Mutex<Option<TickInput>>>;

fn recorded<T>(cur: &Current, pick: impl Fn(&Sensors) -> Option<T>) -> Option<T> {
    cur.lock().ok()?.as_ref().and_then(|i| pick(&i.sensors))
}

macro_rules! replay_device {
    ($name:ident, $trait:ident, $value:ty, $field:ident) => {
        struct $name(Current);
        impl $trait for $name {
            fn read(&mut self, _now: MissionTime) -> Result<Option<Reading<$value>>, DeviceError> {
                Ok(recorded(&self.0, |s| s.$field.clone()))
            }
        }
    };
}

replay_device!(ReplayGps, Gps, GpsFix, gps);
replay_device!(ReplayCompass, Compass, CompassReading, compass);
replay_device!(ReplayBeacon, Beacon, BeaconReport, beacon);
replay_device!(ReplayBlobfinder, Blobfinder, BlobFrame, blobs);
replay_device!(ReplaySonar, Sonar, SonarScan, sonar);
replay_device!(ReplayBasket, Basket, bool, basket);

/// Takes commands and keeps the last, as a real drive would obey it.
struct ReplayDrive(Arc<Mutex<Option<DriveCommand>>>);
impl Drive for ReplayDrive {
    fn command(&mut self, cmd: DriveCommand, _now: MissionTime) -> Result<(), DeviceError> {
        if let Ok(mut last) = self.0.lock() {
            *last = Some(cmd);
        }
        Ok(())
    }
}

struct ReplayArm(Current);
impl Arm for ReplayArm {
    fn command(&mut self, _cmd: ArmCommand, _now: MissionTime) -> Result<(), DeviceError> {
        Ok(())
    }
    fn status(&mut self, _now: MissionTime) -> Result<Option<Reading<ArmPosition>>, DeviceError> {
        Ok(recorded(&self.0, |s| s.arm.clone()))
    }
}

/// The recorded run's devices behind the device traits.
pub struct ReplayRobot {
    robot: Robot,
    current: Current,
    drive: Arc<Mutex<Option<DriveCommand>>>,
}

impl std::fmt::Debug for ReplayRobot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReplayRobot")
            .field("robot", &self.robot)
            .finish_non_exhaustive()
    }
}

impl ReplayRobot {
    /// The devices the recorded rover had.
    pub fn new(devices: &[DeviceKind]) -> Self {
        let current: Current = Arc::default();
        let drive = Arc::default();
        let mut robot = Robot::default();
        let c = || Arc::clone(&current);
        for kind in devices {
            let device = match kind {
                DeviceKind::Drive => Device::Drive(Box::new(ReplayDrive(Arc::clone(&drive)))),
                DeviceKind::Gps => Device::Gps(Box::new(ReplayGps(c()))),
                DeviceKind::Compass => Device::Compass(Box::new(ReplayCompass(c()))),
                DeviceKind::Beacon => Device::Beacon(Box::new(ReplayBeacon(c()))),
                DeviceKind::Blobfinder => Device::Blobfinder(Box::new(ReplayBlobfinder(c()))),
                DeviceKind::Sonar => Device::Sonar(Box::new(ReplaySonar(c()))),
                DeviceKind::Arm => Device::Arm(Box::new(ReplayArm(c()))),
                DeviceKind::Basket => Device::Basket(Box::new(ReplayBasket(c()))),
            };
            robot.install(device);
        }
        Self {
            robot,
            current,
            drive,
        }
    }

    pub fn present(&self) -> Vec<DeviceKind> {
        self.robot.present()
    }

    /// Reads every device at the recorded tick `input`, and the health the
    /// recorded controller saw.
    pub fn sense(&mut self, input: &TickInput) -> (Sensors, Vec<DeviceHealth>) {
        if let Ok(mut cur) = self.current.lock() {
            *cur = Some(input.clone());
        }
        let sensors = self.robot.sense(input.t);
        let health = input.health.iter().map(|h| h.to_health()).collect();
        (sensors, health)
    }

    /// Sends the tick's commands, as the control loop does.
    pub fn act(&mut self, out: &crate::controller::TickOutput, now: MissionTime) {
        self.robot.command_drive(out.drive, now);
        if let Some(cmd) = out.arm {
            self.robot.command_arm(cmd, now);
        }
        self.robot.want_blobfinder(out.wants_camera);
    }

    /// The last drive command the replayed controller sent.
    pub fn last_drive(&self) -> Option<DriveCommand> {
        self.drive.lock().ok().and_then(|d| *d)
    }
}

/// A change of active abstract behaviour.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BehaviorChange {
    pub tick: u64,
    pub t: f64,
    pub behavior: Option<u8>,
}

/// The first tick whose decision differs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Difference {
    pub tick: u64,
    pub t: f64,
    pub recorded: TickDecision,
    pub replayed: TickDecision,
    /// What differs: drive, arm, wants_camera, end.
    pub what: Vec<&'static str>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayReport {
    pub run_id: String,
    pub config: String,
    pub recorded_ticks: usize,
    pub replayed_ticks: usize,
    pub tolerance: f64,
    /// Ticks whose decision differs beyond the tolerance.
    pub differing_ticks: usize,
    pub first_difference: Option<Difference>,
    /// Largest |Δspeed| or |Δturn| over the compared ticks.
    pub max_drive_difference: f64,
    pub recorded_end: Option<String>,
    pub replayed_end: Option<String>,
    pub recorded_timeline: Vec<BehaviorChange>,
    pub replayed_timeline: Vec<BehaviorChange>,
    /// The record stopped early (a file cut short).
    pub record_stopped: Option<String>,
}

impl ReplayReport {
    pub fn identical(&self) -> bool {
        self.differing_ticks == 0 && self.recorded_ticks == self.replayed_ticks
    }
}

fn timeline(decisions: &[TickDecision]) -> Vec<BehaviorChange> {
    let mut out: Vec<BehaviorChange> = Vec::new();
    for d in decisions {
        if out.last().is_none_or(|c| c.behavior != d.active_behavior) {
            out.push(BehaviorChange {
                tick: d.tick,
                t: d.t,
                behavior: d.active_behavior,
            });
        }
    }
    out
}

fn compare(a: &TickDecision, b: &TickDecision, tolerance: f64) -> (Vec<&'static str>, f64) {
    let dd = (a.drive.speed - b.drive.speed)
        .abs()
        .max((a.drive.turn - b.drive.turn).abs());
    let mut what = Vec::new();
    if dd > tolerance || dd.is_nan() {
        what.push("drive");
    }
    if a.arm != b.arm {
        what.push("arm");
    }
    if a.wants_camera != b.wants_camera {
        what.push("wants_camera");
    }
    if a.end != b.end {
        what.push("end");
    }
    (what, dd)
}

/// Feeds `record`'s readings through a fresh controller built from `config`.
pub fn replay(
    record: &RunRecord,
    config: &RoverConfig,
    config_label: &str,
    tolerance: f64,
) -> Result<ReplayReport, String> {
    let mission = record
        .mission
        .as_ref()
        .ok_or("the record has no comeback.run metadata (not a Comeback run record?)")?;
    let inputs = record.inputs()?;
    let recorded = record.decisions()?;
    if inputs.is_empty() {
        return Err("the record holds no controller input".into());
    }
    let load_map = |name: &str| -> Result<Arc<Map>, String> {
        let data = record
            .attachments
            .get(name)
            .ok_or_else(|| format!("the record has no {name} attachment"))?;
        let text = std::str::from_utf8(data).map_err(|e| format!("{name}: {e}"))?;
        Map::from_json(text, name)
            .map(Arc::new)
            .map_err(|e| e.to_string())
    };
    let map = if record.attachments.contains_key("map.json") {
        Some(load_map("map.json")?)
    } else {
        None
    };
    let mut robot = ReplayRobot::new(&mission.devices);
    let tasks = self_config::infer(&Resources {
        devices: robot.present().into_iter().collect(),
        requested: config.tasks.clone(),
        map_loaded: map.is_some(),
        flag_known: true,
    });
    let mut controller = Controller::new(
        config,
        tasks,
        MissionBrief {
            zone: mission.zone,
            flag: mission.flag,
            ground_alt_m: mission.ground_alt_m,
            map,
            map_name: mission.map_name.clone(),
            seed: mission.seed,
            time_limit_s: mission.time_limit_s,
            start_bearing_deg: mission.start_bearing_deg,
        },
    );
    let mut replayed: Vec<TickDecision> = Vec::with_capacity(inputs.len());
    for input in &inputs {
        for control in &input.controls {
            match control {
                Control::Estop(latched) => controller.set_estop(*latched),
                Control::Map { name, attachment } => {
                    controller.set_map(load_map(attachment)?, name.clone())
                }
            }
        }
        controller.set_hold(input.hold);
        if input.abort {
            controller.abort();
        }
        let (sensors, health) = robot.sense(input);
        let out = controller.tick(&sensors, &health).output;
        robot.act(&out, input.t);
        replayed.push(TickDecision {
            tick: input.tick,
            t: input.t,
            drive: out.drive,
            arm: out.arm,
            wants_camera: out.wants_camera,
            end: out.end.map(super::tick::end_name),
            active_behavior: controller.active_behavior(),
        });
        if out.end.is_some() {
            break;
        }
    }
    let mut differing = 0;
    let mut first = None;
    let mut max_dd: f64 = 0.0;
    for (a, b) in recorded.iter().zip(&replayed) {
        let (what, dd) = compare(a, b, tolerance);
        max_dd = max_dd.max(dd);
        if !what.is_empty() {
            differing += 1;
            if first.is_none() {
                first = Some(Difference {
                    tick: a.tick,
                    t: a.t,
                    recorded: a.clone(),
                    replayed: b.clone(),
                    what,
                });
            }
        }
    }
    Ok(ReplayReport {
        run_id: mission.run_id.clone(),
        config: config_label.to_string(),
        recorded_ticks: recorded.len(),
        replayed_ticks: replayed.len(),
        tolerance,
        differing_ticks: differing,
        first_difference: first,
        max_drive_difference: max_dd,
        recorded_end: recorded.iter().find_map(|d| d.end.clone()),
        replayed_end: replayed.iter().find_map(|d| d.end.clone()),
        recorded_timeline: timeline(&recorded),
        replayed_timeline: timeline(&replayed),
        record_stopped: record.stopped.clone(),
    })
}
