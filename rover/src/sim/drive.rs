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
