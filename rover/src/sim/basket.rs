//! The simulated basket sensor (a contact switch or RFID reader under the
//! basket): reports whether the CanSat is aboard, straight from the world,
//! unless the field profile makes it bounce, stick or die.

use super::SimWorld;
use crate::devices::{Basket, DeviceError, MissionTime, Reading};

#[derive(Debug)]
pub struct SimBasket {
    world: SimWorld,
}

impl SimBasket {
    pub fn new(world: SimWorld) -> Self {
        Self { world }
    }
}

impl Basket for SimBasket {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<bool>>, DeviceError> {
        let mut state = self.world.lock();
        state.advance_to(now);
        let aboard = state.cansat.carried;
        if !state.field_on() {
            return Ok(Some(Reading::valid(aboard, now)));
        }
        // The field profile's switch can bounce, stick or go dead.
        let value = state.field.basket_read(now, aboard)?;
        Ok(Some(Reading::valid(value, now)))
    }
}

#[cfg(test)]
mod tests {
    use crate::sim::test_support::world;

    #[test]
    fn reports_what_the_world_says() {
        let w = world(1);
        let mut basket = w.open_basket();
        assert_eq!(
            basket.read(0.1).expect("reads").map(|r| r.value),
            Some(false)
        );
        w.set_cansat_carried(true);
        assert_eq!(
            basket.read(0.2).expect("reads").map(|r| r.value),
            Some(true)
        );
    }
}
