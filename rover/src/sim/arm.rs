//! The simulated pickup arm: one degree of freedom, taking `move_time_s` to
//! go between up and down. A down-then-up cycle picks the CanSat up only
//! when it is on the ground, within reach and in front of the rover; going
//! down while carrying puts it back on the ground.

use super::faults::{injected_error, Availability};
use super::scenario::{ArmParams, FaultDevice};
use super::SimWorld;
use crate::devices::{Arm, ArmCommand, ArmPosition, DeviceError, MissionTime, Reading};
use crate::geo::{wrap_angle, Point};

/// What finishing a move means for the CanSat.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmEvent {
    None,
    ReachedDown,
    ReachedUp,
}

#[derive(Debug, Clone)]
pub struct ArmModel {
    params: ArmParams,
    /// 0 = up, 1 = down; moves at 1 / move_time per second.
    travel: f64,
    target: f64,
    /// The gripper closed on the CanSat at the bottom of the stroke.
    pub gripping: bool,
}

impl ArmModel {
    pub fn new(params: ArmParams) -> Self {
        let start = if params.starts_down { 1.0 } else { 0.0 };
        Self {
            params,
            travel: start,
            target: start,
            gripping: false,
        }
    }

    pub fn command(&mut self, cmd: ArmCommand) {
        self.target = match cmd {
            ArmCommand::Up => 0.0,
            ArmCommand::Down => 1.0,
        };
    }

    pub fn position(&self) -> ArmPosition {
        if self.travel != self.target {
            ArmPosition::Moving
        } else if self.travel == 0.0 {
            ArmPosition::Up
        } else {
            ArmPosition::Down
        }
    }

    pub fn step(&mut self, dt: f64) -> ArmEvent {
        if self.travel == self.target {
            return ArmEvent::None;
        }
        let step = dt / self.params.move_time_s;
        self.travel += (self.target - self.travel).clamp(-step, step);
        match (self.travel == self.target, self.target == 1.0) {
            (true, true) => ArmEvent::ReachedDown,
            (true, false) => ArmEvent::ReachedUp,
            _ => ArmEvent::None,
        }
    }

    /// Whether a CanSat at `target` is where the gripper closes: within
    /// reach of the rover's centre and inside the cone in front of it.
    pub fn can_reach(&self, rover: Point, heading: f64, target: Point) -> bool {
        let d = rover.distance(target);
        if d > self.params.reach_m {
            return false;
        }
        // Right under the rover's centre counts as in front: nothing to aim.
        d < 1e-6
            || wrap_angle(rover.heading_to(target) - heading).abs()
                <= self.params.front_half_angle_deg.to_radians()
    }

    /// Where a CanSat put down lands: just in front of the rover.
    pub fn drop_point(&self, rover: Point, heading: f64) -> Point {
        rover.offset(heading, self.params.reach_m / 2.0)
    }
}

#[derive(Debug)]
pub struct SimArm {
    world: SimWorld,
}

impl SimArm {
    pub fn new(world: SimWorld) -> Self {
        Self { world }
    }
}

impl Arm for SimArm {
    fn command(&mut self, cmd: ArmCommand, now: MissionTime) -> Result<(), DeviceError> {
        let mut state = self.world.lock();
        state.advance_to(now);
        match state.faults.availability(FaultDevice::Arm, now) {
            Availability::Error => Err(injected_error(FaultDevice::Arm, now)),
            Availability::Silent => Ok(()),
            Availability::Normal => {
                state.arm.command(cmd);
                Ok(())
            }
        }
    }

    fn status(&mut self, now: MissionTime) -> Result<Option<Reading<ArmPosition>>, DeviceError> {
        let mut state = self.world.lock();
        state.advance_to(now);
        match state.faults.availability(FaultDevice::Arm, now) {
            Availability::Error => Err(injected_error(FaultDevice::Arm, now)),
            Availability::Silent => Ok(None),
            Availability::Normal => Ok(Some(Reading::valid(state.arm.position(), now))),
        }
    }
}
