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

    /// Half-angle of the cone the CanSat must be in, degrees.
    pub fn half_angle_deg(&self) -> f64 {
        self.params.front_half_angle_deg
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

#[cfg(test)]
mod tests {
    use crate::devices::{Arm, ArmCommand, ArmPosition};
    use crate::geo::Point;
    use crate::sim::test_support::world;
    use crate::sim::SimWorld;

    /// Down, wait, up, wait: the thesis's armPickup sequence. Returns the
    /// time after the cycle.
    fn cycle(arm: &mut dyn Arm, w: &SimWorld, from: f64) -> f64 {
        arm.command(ArmCommand::Down, from).expect("arm ok");
        let mid = arm.status(from + 0.5).expect("ok").expect("status");
        assert_eq!(mid.value, ArmPosition::Moving);
        w.step_to(from + 2.0);
        assert_eq!(
            arm.status(from + 2.0).expect("ok").map(|r| r.value),
            Some(ArmPosition::Down)
        );
        arm.command(ArmCommand::Up, from + 2.0).expect("arm ok");
        w.step_to(from + 4.0);
        assert_eq!(
            arm.status(from + 4.0).expect("ok").map(|r| r.value),
            Some(ArmPosition::Up)
        );
        from + 4.0
    }

    fn placed(offset: (f64, f64)) -> (SimWorld, Box<dyn Arm>) {
        let w = world(1);
        let t = w.truth();
        // The white_lake rover starts facing North.
        w.place_cansat(Point::new(t.rover.x + offset.0, t.rover.y + offset.1));
        let arm = w.open_arm();
        (w, arm)
    }

    #[test]
    fn picks_up_a_cansat_in_front_and_within_reach() {
        let (w, mut arm) = placed((0.1, 0.6));
        assert_eq!(
            arm.status(0.0).expect("ok").map(|r| r.value),
            Some(ArmPosition::Up)
        );
        cycle(arm.as_mut(), &w, 1.0);
        assert!(w.truth().cansat_carried);
        // It rides along and is set down by the next stroke.
        let t = cycle(arm.as_mut(), &w, 10.0);
        let truth = w.truth();
        assert!(!truth.cansat_carried && truth.cansat_landed, "{t}");
    }

    #[test]
    fn misses_a_cansat_out_of_reach_or_behind() {
        for offset in [(0.0, 1.2), (0.0, -0.5), (0.6, 0.2)] {
            let (w, mut arm) = placed(offset);
            cycle(arm.as_mut(), &w, 1.0);
            assert!(!w.truth().cansat_carried, "picked up at {offset:?}");
        }
    }

    #[test]
    fn does_not_catch_a_cansat_still_in_the_air() {
        let w = world(1);
        let mut arm = w.open_arm();
        cycle(arm.as_mut(), &w, 1.0);
        assert!(!w.truth().cansat_carried);
    }
}
