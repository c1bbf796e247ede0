//! `Robot`: the devices a rover actually has, read once per tick into
//! `Sensors`, with each device's health tracked for telemetry and for the
//! controller's degradation rules (thesis 3.2.3: a missing or failed device
//! gives the behaviours nothing, never a panic).

use super::link_stats::{LinkStats, LinkStatsSnapshot};
use super::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;

/// Everything sensed in one tick. A field is `None` when the device does not
/// exist, failed this tick, or had nothing fresh.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Sensors {
    pub now: MissionTime,
    pub gps: Option<Reading<GpsFix>>,
    pub compass: Option<Reading<CompassReading>>,
    pub beacon: Option<Reading<BeaconReport>>,
    pub blobs: Option<Reading<BlobFrame>>,
    pub sonar: Option<Reading<SonarScan>>,
    pub arm: Option<Reading<ArmPosition>>,
    pub basket: Option<Reading<bool>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DeviceStatus {
    /// Answering, with data newer than its staleness limit.
    Ok,
    /// Answering but nothing fresh for longer than its staleness limit.
    Stale,
    /// Its last call returned an error.
    Failed,
    /// Not present on this rover.
    Absent,
}

/// Health of one device, as shown in telemetry.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeviceHealth {
    pub name: String,
    pub kind: DeviceKind,
    pub status: DeviceStatus,
    /// Seconds since its last reading (or last successful command), if any.
    pub age_s: Option<f64>,
    /// The last error, when failed.
    pub error: Option<String>,
    /// What its link carried (hardware devices): good and refused
    /// messages, the error rate, timeouts, reopens, device values.
    pub link: Option<LinkStatsSnapshot>,
}

#[derive(Debug, Clone)]
struct HealthTracker {
    name: String,
    present: bool,
    stale_after_s: f64,
    last_ok: Option<MissionTime>,
    last_error: Option<String>,
}

impl HealthTracker {
    fn new(kind: DeviceKind, present: bool) -> Self {
        Self {
            name: kind.name().to_string(),
            present,
            stale_after_s: default_stale_after(kind),
            last_ok: None,
            last_error: None,
        }
    }

    fn record<T>(&mut self, result: Result<Option<T>, DeviceError>, now: MissionTime) -> Option<T> {
        match result {
            Ok(Some(v)) => {
                self.last_ok = Some(now);
                self.last_error = None;
                Some(v)
            }
            Ok(None) => {
                self.last_error = None;
                None
            }
            Err(e) => {
                if self.last_error.as_deref() != Some(e.message.as_str()) {
                    tracing::warn!(target: "robot", device = %self.name, error = %e, "device failed");
                }
                self.last_error = Some(e.message);
                None
            }
        }
    }

    /// `idle`: nobody asked this device for data, so silence is not staleness.
    fn health(&self, kind: DeviceKind, now: MissionTime, idle: bool) -> DeviceHealth {
        let age_s = self.last_ok.map(|t| now - t);
        let status = if !self.present {
            DeviceStatus::Absent
        } else if self.last_error.is_some() {
            DeviceStatus::Failed
        } else if !idle && age_s.is_none_or(|a| a > self.stale_after_s) {
            DeviceStatus::Stale
        } else {
            DeviceStatus::Ok
        };
        DeviceHealth {
            name: self.name.clone(),
            kind,
            status,
            age_s,
            error: self.last_error.clone(),
            link: None,
        }
    }
}

/// How long a device may go without fresh data before it counts as stale.
/// The beacon is slow and lossy by nature; the others report several times
/// a second.
fn default_stale_after(kind: DeviceKind) -> f64 {
    match kind {
        DeviceKind::Beacon => 10.0,
        DeviceKind::Gps => 3.0,
        _ => 2.0,
    }
}

/// One device of any kind, boxed: what `Robot::install` takes and
/// `Robot::take` gives back.
pub enum Device {
    Drive(Box<dyn Drive>),
    Gps(Box<dyn Gps>),
    Compass(Box<dyn Compass>),
    Beacon(Box<dyn Beacon>),
    Blobfinder(Box<dyn Blobfinder>),
    Sonar(Box<dyn Sonar>),
    Arm(Box<dyn Arm>),
    Basket(Box<dyn Basket>),
}

impl Device {
    pub fn kind(&self) -> DeviceKind {
        match self {
            Device::Drive(_) => DeviceKind::Drive,
            Device::Gps(_) => DeviceKind::Gps,
            Device::Compass(_) => DeviceKind::Compass,
            Device::Beacon(_) => DeviceKind::Beacon,
            Device::Blobfinder(_) => DeviceKind::Blobfinder,
            Device::Sonar(_) => DeviceKind::Sonar,
            Device::Arm(_) => DeviceKind::Arm,
            Device::Basket(_) => DeviceKind::Basket,
        }
    }
}

impl fmt::Debug for Device {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Device::{:?}", self.kind())
    }
}

/// The devices one rover has. Any of them may be absent. Devices go in through `install` (or `with`), one `Device` at a time,
/// and are reached only through the robot's own calls (`sense`,
/// `command_drive`, `command_arm`), so each device's health is tracked on
/// every call.
#[derive(Default)]
pub struct Robot {
    drive: Option<Box<dyn Drive>>,
    gps: Option<Box<dyn Gps>>,
    compass: Option<Box<dyn Compass>>,
    beacon: Option<Box<dyn Beacon>>,
    blobfinder: Option<Box<dyn Blobfinder>>,
    sonar: Option<Box<dyn Sonar>>,
    arm: Option<Box<dyn Arm>>,
    basket: Option<Box<dyn Basket>>,
    health: BTreeMap<DeviceKind, HealthTracker>,
    /// The link counters of hardware devices, for telemetry.
    links: BTreeMap<DeviceKind, Arc<LinkStats>>,
    /// Whether the controller needs camera frames this tick (rendering or
    /// capturing them costs; the blobfinder is read only on demand).
    blobfinder_wanted: bool,
    /// Whether a viewer (the calibration page) wants a frame this tick.
    /// Such frames go to the viewer only, never into `Sensors`, so watching
    /// never changes what the controller decides.
    blobfinder_watched: bool,
}

impl fmt::Debug for Robot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Robot")
            .field("present", &self.present())
            .finish()
    }
}

impl Robot {
    /// Puts `device` in, in place of any device of its kind.
    pub fn install(&mut self, device: Device) {
        let kind = device.kind();
        match device {
            Device::Drive(d) => self.drive = Some(d),
            Device::Gps(d) => self.gps = Some(d),
            Device::Compass(d) => self.compass = Some(d),
            Device::Beacon(d) => self.beacon = Some(d),
            Device::Blobfinder(d) => self.blobfinder = Some(d),
            Device::Sonar(d) => self.sonar = Some(d),
            Device::Arm(d) => self.arm = Some(d),
            Device::Basket(d) => self.basket = Some(d),
        }
        if let Some(tracker) = self.health.get_mut(&kind) {
            tracker.present = true;
        }
    }

    /// This robot with `device` installed (a robot built in one expression).
    pub fn with(mut self, device: Device) -> Self {
        self.install(device);
        self
    }

    /// Takes the device of `kind` out, to wrap it (the control-loop
    /// watchdog goes around the drive) and install it again.
    pub fn take(&mut self, kind: DeviceKind) -> Option<Device> {
        let device = match kind {
            DeviceKind::Drive => self.drive.take().map(Device::Drive),
            DeviceKind::Gps => self.gps.take().map(Device::Gps),
            DeviceKind::Compass => self.compass.take().map(Device::Compass),
            DeviceKind::Beacon => self.beacon.take().map(Device::Beacon),
            DeviceKind::Blobfinder => self.blobfinder.take().map(Device::Blobfinder),
            DeviceKind::Sonar => self.sonar.take().map(Device::Sonar),
            DeviceKind::Arm => self.arm.take().map(Device::Arm),
            DeviceKind::Basket => self.basket.take().map(Device::Basket),
        };
        if let Some(tracker) = self.health.get_mut(&kind) {
            tracker.present = false;
        }
        device
    }

    /// The kinds of device this robot has.
    pub fn present(&self) -> Vec<DeviceKind> {
        DeviceKind::ALL
            .into_iter()
            .filter(|k| self.has(*k))
            .collect()
    }

    pub fn has(&self, kind: DeviceKind) -> bool {
        match kind {
            DeviceKind::Drive => self.drive.is_some(),
            DeviceKind::Gps => self.gps.is_some(),
            DeviceKind::Compass => self.compass.is_some(),
            DeviceKind::Beacon => self.beacon.is_some(),
            DeviceKind::Blobfinder => self.blobfinder.is_some(),
            DeviceKind::Sonar => self.sonar.is_some(),
            DeviceKind::Arm => self.arm.is_some(),
            DeviceKind::Basket => self.basket.is_some(),
        }
    }

    fn tracker(&mut self, kind: DeviceKind) -> &mut HealthTracker {
        let present = self.has(kind);
        self.health
            .entry(kind)
            .or_insert_with(|| HealthTracker::new(kind, present))
    }

    /// Reads every device once. Errors are recorded in the device's health
    /// and turn into `None`: the tick goes on.
    pub fn sense(&mut self, now: MissionTime) -> Sensors {
        let gps = self.gps.as_mut().map(|d| d.read(now));
        let compass = self.compass.as_mut().map(|d| d.read(now));
        let beacon = self.beacon.as_mut().map(|d| d.read(now));
        let wanted = self.blobfinder_wanted;
        let read = wanted || self.blobfinder_watched;
        let blobs = self
            .blobfinder
            .as_mut()
            .filter(|_| read)
            .map(|d| d.read(now));
        let sonar = self.sonar.as_mut().map(|d| d.read(now));
        let arm = self.arm.as_mut().map(|d| d.status(now));
        let basket = self.basket.as_mut().map(|d| d.read(now));
        Sensors {
            now,
            gps: gps.and_then(|r| self.tracker(DeviceKind::Gps).record(r, now)),
            compass: compass.and_then(|r| self.tracker(DeviceKind::Compass).record(r, now)),
            beacon: beacon.and_then(|r| self.tracker(DeviceKind::Beacon).record(r, now)),
            blobs: blobs
                .and_then(|r| self.tracker(DeviceKind::Blobfinder).record(r, now))
                .filter(|_| wanted),
            sonar: sonar.and_then(|r| self.tracker(DeviceKind::Sonar).record(r, now)),
            arm: arm.and_then(|r| self.tracker(DeviceKind::Arm).record(r, now)),
            basket: basket.and_then(|r| self.tracker(DeviceKind::Basket).record(r, now)),
        }
    }

    /// Shows `stats` (a hardware device's link counters) in the health of
    /// `kind`; the device traits stay as they are.
    pub fn attach_link_stats(&mut self, kind: DeviceKind, stats: Arc<LinkStats>) {
        self.links.insert(kind, stats);
    }

    /// Asks for camera frames (or stops asking) from the next `sense` on.
    pub fn want_blobfinder(&mut self, wanted: bool) {
        self.blobfinder_wanted = wanted;
    }

    /// Reads the blobfinder for a viewer (or stops) from the next `sense` on.
    pub fn watch_blobfinder(&mut self, watched: bool) {
        self.blobfinder_watched = watched;
    }

    /// Sends the drive command. Returns false when there is no drive or it failed.
    pub fn command_drive(&mut self, cmd: DriveCommand, now: MissionTime) -> bool {
        let Some(drive) = self.drive.as_mut() else {
            return false;
        };
        let result = drive.command(cmd, now).map(Some);
        self.tracker(DeviceKind::Drive)
            .record(result, now)
            .is_some()
    }

    /// Sends an arm command. Returns false when there is no arm or it failed.
    pub fn command_arm(&mut self, cmd: ArmCommand, now: MissionTime) -> bool {
        let Some(arm) = self.arm.as_mut() else {
            return false;
        };
        let result = arm.command(cmd, now).map(Some);
        self.tracker(DeviceKind::Arm).record(result, now).is_some()
    }

    /// Health of every kind of device, present or not, in a fixed order.
    pub fn health(&mut self, now: MissionTime) -> Vec<DeviceHealth> {
        let camera_idle = !self.blobfinder_wanted;
        DeviceKind::ALL
            .into_iter()
            .map(|k| {
                let idle = k == DeviceKind::Blobfinder && camera_idle;
                let mut h = self.tracker(k).health(k, now, idle);
                h.link = self.links.get(&k).map(|l| l.snapshot());
                h
            })
            .collect()
    }

    /// Whether a present device's last call failed.
    pub fn has_failed(&mut self, kind: DeviceKind) -> bool {
        self.has(kind) && self.tracker(kind).last_error.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::link_stats::Refusal;
    use super::*;

    struct Silent;
    impl Gps for Silent {
        fn read(&mut self, _now: MissionTime) -> Result<Option<Reading<GpsFix>>, DeviceError> {
            Ok(None)
        }
    }

    #[test]
    fn a_taken_device_is_absent_until_installed_again() {
        let mut robot = Robot::default().with(Device::Gps(Box::new(Silent)));
        let status = |robot: &mut Robot| {
            robot
                .health(1.0)
                .into_iter()
                .find(|h| h.kind == DeviceKind::Gps)
                .map(|h| h.status)
        };
        assert_eq!(status(&mut robot), Some(DeviceStatus::Stale));
        let gps = robot.take(DeviceKind::Gps).expect("a gps was installed");
        assert_eq!(gps.kind(), DeviceKind::Gps);
        assert!(!robot.has(DeviceKind::Gps));
        assert_eq!(status(&mut robot), Some(DeviceStatus::Absent));
        assert!(robot.take(DeviceKind::Gps).is_none());
        robot.install(gps);
        assert_eq!(robot.present(), vec![DeviceKind::Gps]);
        assert_eq!(status(&mut robot), Some(DeviceStatus::Stale));
    }

    #[test]
    fn a_device_link_shows_its_error_rate_in_health() {
        let mut robot = Robot::default().with(Device::Gps(Box::new(Silent)));
        let stats = Arc::new(LinkStats::new());
        robot.attach_link_stats(DeviceKind::Gps, Arc::clone(&stats));
        for _ in 0..3 {
            stats.good();
        }
        stats.refuse(Refusal::Checksum, "*00");
        let health = robot.health(1.0);
        let gps = health.iter().find(|h| h.kind == DeviceKind::Gps).unwrap();
        let link = gps.link.as_ref().expect("the gps has a link");
        assert_eq!((link.good, link.refused), (3, 1));
        assert_eq!(link.error_rate, 0.25);
        let compass = health
            .iter()
            .find(|h| h.kind == DeviceKind::Compass)
            .unwrap();
        assert!(compass.link.is_none());
        let json = serde_json::to_value(gps).unwrap();
        assert_eq!(json["link"]["refused_by_reason"]["checksum"], 1);
    }
}
