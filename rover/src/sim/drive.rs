//! The simulated motor controller: takes normalised speed/turn commands and
//! hands them to the rover dynamics (which apply the limits and the
//! watchdog). A drive in "silence" swallows commands, so the watchdog stops
//! the rover, as a controller with a dead serial line would.

use super::faults::{injected_error, Availability};
use super::scenario::FaultDevice;
use super::SimWorld;
use crate::devices::{DeviceError, Drive, DriveCommand, MissionTime};

#[derive(Debug)]
pub struct SimDrive {
    world: SimWorld,
}

impl SimDrive {
    pub fn new(world: SimWorld) -> Self {
        Self { world }
    }
}

impl Drive for SimDrive {
    fn command(&mut self, cmd: DriveCommand, now: MissionTime) -> Result<(), DeviceError> {
        let mut state = self.world.lock();
        state.advance_to(now);
        match state.faults.availability(FaultDevice::Drive, now) {
            Availability::Error => Err(injected_error(FaultDevice::Drive, now)),
            Availability::Silent => Ok(()),
            Availability::Normal => {
                state.rover.command(cmd, now);
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::devices::DriveCommand;
    use crate::sim::test_support::world;

    #[test]
    fn drives_at_top_speed_and_the_watchdog_stops_it() {
        let w = world(1);
        let mut drive = w.open_drive();
        for k in 0..100 {
            drive
                .command(
                    DriveCommand {
                        speed: 1.0,
                        turn: 0.0,
                    },
                    k as f64 * 0.1,
                )
                .expect("drive ok");
        }
        w.step_to(10.0);
        let t = w.truth();
        assert!((t.speed_mps - 4.5).abs() < 1e-9, "speed {}", t.speed_mps);
        assert!(!t.watchdog_stopped);
        // Last command at 9.9 s: stopped by 9.9 + 1 + 4.5 / 1.5 s.
        w.step_to(14.0);
        let t = w.truth();
        assert!(t.watchdog_stopped);
        assert_eq!(t.speed_mps, 0.0);
        // North at the start: it went north, not east.
        let start = w.rover_path()[0];
        assert!(t.rover.y - start.y > 30.0 && (t.rover.x - start.x).abs() < 1e-6);
    }
}
