//! The world's state and its fixed-step clock: rover, CanSat, wind, arm and
//! every sensor model, advanced together in 0.02 s steps. Sensors sample on
//! their own schedules inside the step, so what a device reports depends on
//! the simulated time only, never on how often (or whether) it is read.

use super::arm::{ArmEvent, ArmModel};
use super::beacon::{BeaconModel, Link};
use super::cansat::Cansat;
use super::compass::CompassModel;
use super::faults::FaultSchedule;
use super::field::{aim_fraction, FieldModel};
use super::gps::GpsModel;
use super::rng::{stream, Stream};
use super::rover_dynamics::{Circle, RoverDynamics};
use super::scenario::{DropParams, FaultDevice, Scenario};
use super::sonar::SonarModel;
use super::wind::Wind;
use crate::devices::Reading;
use crate::geo::{bearing_deg_to_heading, LatLon, Point, UtmZone};

/// Physics step. Small enough for the arm's 1.5 s stroke and a 50 Hz sensor.
pub const DT: f64 = 0.02;

/// The rover's path is recorded at least this often...
const PATH_EVERY_S: f64 = 0.5;
/// ...and at least every this many metres.
const PATH_EVERY_M: f64 = 1.0;

/// A sensor's latest sample and when it was taken.
#[derive(Debug, Clone, PartialEq)]
pub struct Sampled<T> {
    pub stamp: f64,
    pub value: T,
}

impl<T: Clone> Sampled<T> {
    /// The latest sample as a reading if this reader has not had it yet.
    pub fn fresh(latest: &Option<Sampled<T>>, last_stamp: &mut Option<f64>) -> Option<Reading<T>> {
        let s = latest.as_ref()?;
        if last_stamp.is_some_and(|l| s.stamp <= l) {
            return None;
        }
        *last_stamp = Some(s.stamp);
        Some(Reading::valid(s.value.clone(), s.stamp))
    }
}

/// A fixed-rate sampling schedule: sample k is due at k / rate seconds.
/// Counting samples (not adding periods) keeps long runs from drifting.
#[derive(Debug, Clone)]
pub struct Schedule {
    rate_hz: f64,
    next: u64,
}

impl Schedule {
    pub fn new(rate_hz: f64) -> Self {
        Self { rate_hz, next: 0 }
    }

    /// Whether a sample is due at `t`; if so, counts it as taken.
    pub fn take(&mut self, t: f64) -> bool {
        if t + 1e-9 >= self.next as f64 / self.rate_hz {
            // Catch up without a burst if a rate exceeds the step rate.
            self.next = ((t + 1e-9) * self.rate_hz).floor() as u64 + 1;
            true
        } else {
            false
        }
    }
}

#[derive(Debug, Clone)]
pub struct WorldState {
    pub zone: UtmZone,
    pub ground_alt_m: f64,
    steps: u64,
    pub wind: Wind,
    pub rover: RoverDynamics,
    pub cansat: Cansat,
    pub arm: ArmModel,
    pub gps: GpsModel,
    pub compass: CompassModel,
    pub beacon: BeaconModel,
    pub sonar: SonarModel,
    pub faults: FaultSchedule,
    /// The field profile's realism (inert in nominal scenarios).
    pub field: FieldModel,
    /// Whether any of it is on: the nominal path skips it entirely.
    field_on: bool,
    release_at_s: f64,
    pub obstacles: Vec<Circle>,
    pub flag: Point,
    pub path: Vec<Point>,
    last_path_t: f64,
    drop: DropParams,
    carried_for_s: f64,
    drops: u32,
}

/// Lat/lon -> the mission frame. Scenario validation already refused
/// coordinates UTM cannot take, so a failure here is a bug worth logging,
/// not a reason to refuse the run.
pub fn project(zone: UtmZone, p: LatLon) -> Point {
    zone.to_point(p).unwrap_or_else(|e| {
        tracing::error!(target: "sim", error = %e, "cannot project scenario point");
        Point::default()
    })
}

impl WorldState {
    pub fn new(s: &Scenario, seed: u64, zone: UtmZone) -> Self {
        let start = project(zone, s.start_lat_lon());
        let release = project(zone, s.release_lat_lon());
        let obstacles = s
            .obstacles
            .iter()
            .map(|o| Circle {
                centre: project(zone, LatLon::new(o.lat, o.lon)),
                radius: o.radius_m,
            })
            .collect();
        let mut state = Self {
            zone,
            ground_alt_m: s.ground_alt_m,
            steps: 0,
            wind: Wind::new(&s.wind, stream(seed, Stream::Wind)),
            rover: RoverDynamics::new(s.rover, start, bearing_deg_to_heading(s.start.bearing_deg)),
            cansat: Cansat::new(&s.cansat, release, stream(seed, Stream::Cansat)),
            arm: ArmModel::new(s.arm),
            gps: GpsModel::new(s.gps, stream(seed, Stream::Gps)),
            compass: CompassModel::new(s.compass, stream(seed, Stream::Compass)),
            beacon: BeaconModel::new(s.beacon, stream(seed, Stream::Beacon)),
            sonar: SonarModel::new(s.sonar, stream(seed, Stream::Sonar)),
            faults: FaultSchedule::new(&s.faults),
            field: FieldModel::new(s, seed, zone),
            field_on: s.field.any(),
            release_at_s: s.cansat.release_at_s,
            obstacles,
            flag: project(zone, s.flag_lat_lon()),
            path: vec![start],
            last_path_t: 0.0,
            drop: s.drop,
            carried_for_s: 0.0,
            drops: 0,
        };
        state.flag = state.field.true_flag(state.flag);
        state.rover.heading =
            bearing_deg_to_heading(state.field.true_start_bearing_deg(s.start.bearing_deg));
        // Sensors have something to say from the first tick on.
        state.sample_sensors(0.0);
        state
    }

    /// Whether the scenario turns on any field realism.
    pub fn field_on(&self) -> bool {
        self.field_on
    }

    /// Current mission time.
    pub fn time(&self) -> f64 {
        self.steps as f64 * DT
    }

    /// Steps until mission time `t` (rounded down to the step grid). Time
    /// never goes back: an earlier `t` is a no-op.
    pub fn advance_to(&mut self, t: f64) {
        let target = ((t + 1e-9) / DT).floor();
        if !target.is_finite() || target <= self.steps as f64 {
            return;
        }
        let target = target as u64;
        while self.steps < target {
            self.step();
        }
    }

    fn step(&mut self) {
        self.steps += 1;
        let t = self.time();
        self.wind.step(DT);
        let before = (
            self.rover.position,
            self.rover.heading,
            self.rover.distance_m,
        );
        self.rover.step(DT, t, &self.obstacles);
        if self.field_on && self.field.has_terrain() {
            self.slip(before);
        }
        self.step_arm();
        let held = self.cansat.carried || self.arm.gripping;
        if held {
            self.cansat.position = self.rover.position;
        }
        self.step_drop();
        self.cansat
            .step(DT, t, self.wind.velocity(), self.rover.position);
        if self.field_on && self.cansat.landed && !held {
            if let Some((dx, dy)) = self.field.drag(self.wind.velocity(), DT) {
                self.cansat.position.x += dx;
                self.cansat.position.y += dy;
            }
        }
        self.sample_sensors(t);
        self.record_path(t);
    }

    /// Slip and slopes: the rover moves over the ground by only part of
    /// what its tracks did this step (turns included: skid steering slips
    /// most there).
    fn slip(&mut self, before: (Point, f64, f64)) {
        let (p0, h0, d0) = before;
        let k = self.field.traction(p0, h0);
        let r = &mut self.rover;
        r.position = Point::new(
            p0.x + (r.position.x - p0.x) * k,
            p0.y + (r.position.y - p0.y) * k,
        );
        r.heading = crate::geo::wrap_angle(h0 + crate::geo::wrap_angle(r.heading - h0) * k);
        r.distance_m = d0 + (r.distance_m - d0) * k;
    }

    /// The scenario's drop: out of the basket, onto the ground behind the rover.
    fn step_drop(&mut self) {
        if !self.cansat.carried {
            self.carried_for_s = 0.0;
            return;
        }
        self.carried_for_s += DT;
        let Some(after) = self.drop.after_pickup_s else {
            return;
        };
        if self.drops < self.drop.times && self.carried_for_s >= after {
            let at = self
                .rover
                .position
                .offset(self.rover.heading + std::f64::consts::PI, 1.0);
            self.cansat.drop_at(at);
            self.drops += 1;
            tracing::info!(target: "sim", x = at.x, y = at.y, drops = self.drops, "the cansat fell out of the basket");
        }
    }

    fn step_arm(&mut self) {
        let (pos, heading) = (self.rover.position, self.rover.heading);
        match self.arm.step(DT) {
            ArmEvent::None => {}
            ArmEvent::ReachedDown => {
                if self.cansat.carried || self.arm.gripping {
                    // Going down with the CanSat in the gripper sets it down.
                    self.arm.gripping = false;
                    let at = self.arm.drop_point(pos, heading);
                    self.cansat.drop_at(at);
                    tracing::info!(target: "sim", x = at.x, y = at.y, "arm put the cansat down");
                } else if self.cansat.landed
                    && self.arm.can_reach(pos, heading, self.cansat.position)
                    && self.grasp_holds(pos, heading)
                {
                    self.arm.gripping = true;
                    tracing::info!(target: "sim", "arm closed on the cansat");
                } else if self.cansat.landed {
                    // The truth a team debugging a pickup wants (the
                    // controller never reads it).
                    let c = self.cansat.position;
                    tracing::debug!(
                        target: "sim",
                        distance_m = pos.distance(c),
                        off_axis_deg = crate::geo::wrap_angle(pos.heading_to(c) - heading).to_degrees(),
                        "arm closed on nothing"
                    );
                }
            }
            ArmEvent::ReachedUp => {
                if self.arm.gripping {
                    self.arm.gripping = false;
                    self.cansat.carried = true;
                    tracing::info!(target: "sim", "cansat picked up");
                }
            }
        }
    }

    /// The field profile's grasp model: a grab within reach may still slip
    /// off the can (aimed off-centre, arm pushed by the wind).
    fn grasp_holds(&mut self, pos: Point, heading: f64) -> bool {
        if !self.field_on {
            return true;
        }
        let aim = aim_fraction(
            pos,
            heading,
            self.cansat.position,
            self.arm.half_angle_deg(),
        );
        let (we, wn) = self.wind.velocity();
        let holds = self.field.grasp_holds(aim, we.hypot(wn));
        if !holds {
            tracing::info!(target: "sim", aim, "the gripper slipped off the cansat");
        }
        holds
    }

    fn sample_sensors(&mut self, t: f64) {
        let rover = self.rover.position;
        let heading = self.rover.heading;
        if self.gps.schedule.take(t) {
            let stuck = self.faults.stuck(FaultDevice::Gps, t);
            if self.field_on {
                self.sample_field_gps(t, stuck);
            } else {
                self.gps
                    .sample(t, rover, self.ground_alt_m, self.zone, stuck);
            }
        }
        if self.compass.schedule.take(t) {
            let mut bias = self.faults.bias_deg(FaultDevice::Compass, t);
            let mut stuck = self.faults.stuck(FaultDevice::Compass, t);
            if self.field_on {
                let r = &self.rover;
                bias += self
                    .field
                    .compass_offset_deg(t, r.position, heading, r.speed, r.turn_rate);
                stuck = stuck || self.field.compass_frozen(t);
            }
            self.compass.sample(t, heading, bias, stuck);
            if self.field_on && !stuck {
                if let (Some(garbage), Some(latest)) =
                    (self.field.compass_garbage(t), self.compass.latest.as_mut())
                {
                    latest.value.bearing_deg = garbage;
                }
            }
        }
        let first_fix = !self.field_on || self.field.beacon_ready(t - self.release_at_s);
        if self.cansat.released(t) && first_fix && self.beacon.schedule.take(t) {
            let link = Link {
                cansat: self.cansat.position,
                alt_agl_m: self.cansat.alt_agl_m,
                rover,
            };
            self.beacon.transmit(t, link, self.ground_alt_m, self.zone);
        }
        if self.sonar.schedule.take(t) {
            self.sonar.sample(t, rover, heading, &self.obstacles);
        }
    }

    /// A GPS fix in the field: multipath and thin-sky noise on top of the
    /// receiver's own error, the satellite count and HDOP it had, and no
    /// fix at all during an outage.
    fn sample_field_gps(&mut self, t: f64, stuck: bool) {
        let before = self.gps.latest.clone();
        let (dx, dy) = self.field.gps_offset(t, self.gps.noise_sigma_m());
        let antenna = Point::new(self.rover.position.x + dx, self.rover.position.y + dy);
        self.gps
            .sample(t, antenna, self.ground_alt_m, self.zone, stuck);
        if self.field.gps_outage(t) {
            self.gps.latest = before;
            return;
        }
        if let (Some((sats, hdop)), Some(latest)) =
            (self.field.gps_quality(t), self.gps.latest.as_mut())
        {
            latest.value.sats = sats;
            latest.value.hdop = hdop;
        }
    }

    fn record_path(&mut self, t: f64) {
        let pos = self.rover.position;
        let moved = self
            .path
            .last()
            .is_none_or(|last| last.distance(pos) >= PATH_EVERY_M);
        if moved || t - self.last_path_t >= PATH_EVERY_S - 1e-9 {
            self.path.push(pos);
            self.last_path_t = t;
        }
    }
}
