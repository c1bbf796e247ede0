//! The CanSat's radio beacon as received on the rover: a position report
//! (the CanSat's own GPS, with its own noise) at the configured rate, lost
//! at random, and only heard within radio range. Range grows with the
//! CanSat's height: from the sky it carries for kilometres, from the lake
//! bed only a few hundred metres (thesis 4.1).

use super::faults::{injected_error, Availability};
use super::rng::{normal, uniform};
use super::scenario::{BeaconParams, FaultDevice};
use super::world::{Sampled, Schedule};
use super::SimWorld;
use crate::devices::{Beacon, BeaconReport, DeviceError, MissionTime, Reading};
use crate::geo::{Point, UtmZone};
use rand_chacha::ChaCha8Rng;

#[derive(Debug, Clone)]
pub struct BeaconModel {
    params: BeaconParams,
    rng: ChaCha8Rng,
    pub schedule: Schedule,
    /// Packets the CanSat has sent, heard or not.
    pub sent: u32,
    /// Packets the rover heard.
    pub received: u32,
    pub latest: Option<Sampled<BeaconReport>>,
}

/// Where the CanSat and the rover are when a packet goes out.
#[derive(Debug, Clone, Copy)]
pub struct Link {
    pub cansat: Point,
    pub alt_agl_m: f64,
    pub rover: Point,
}

impl BeaconModel {
    pub fn new(params: BeaconParams, rng: ChaCha8Rng) -> Self {
        Self {
            params,
            rng,
            schedule: Schedule::new(params.rate_hz),
            sent: 0,
            received: 0,
            latest: None,
        }
    }

    /// Radio range for a CanSat `alt_agl_m` above the ground.
    pub fn range_m(&self, alt_agl_m: f64) -> f64 {
        self.params.ground_range_m + self.params.range_per_alt_m * alt_agl_m.max(0.0)
    }

    /// One packet sent at `t`. The draws happen whether or not it is heard,
    /// so where the rover drives does not change later packets' noise.
    pub fn transmit(&mut self, t: f64, link: Link, ground_alt_m: f64, zone: UtmZone) {
        let p = &self.params;
        let lost = uniform(&mut self.rng) < p.loss;
        let nx = normal(&mut self.rng, p.noise_sigma_m);
        let ny = normal(&mut self.rng, p.noise_sigma_m);
        let nz = normal(&mut self.rng, 1.5 * p.noise_sigma_m);
        self.sent += 1;
        let in_range = link.cansat.distance(link.rover) <= self.range_m(link.alt_agl_m);
        if lost || !in_range {
            return;
        }
        let measured = Point::new(link.cansat.x + nx, link.cansat.y + ny);
        match zone.to_lat_lon(measured) {
            Ok(position) => {
                self.received += 1;
                self.latest = Some(Sampled {
                    stamp: t,
                    value: BeaconReport {
                        position,
                        alt_m: ground_alt_m + link.alt_agl_m + nz,
                        packet: Some(self.sent),
                    },
                });
            }
            Err(e) => tracing::warn!(target: "sim", error = %e, "beacon report not convertible"),
        }
    }
}

#[derive(Debug)]
pub struct SimBeacon {
    world: SimWorld,
    last_stamp: Option<f64>,
}

impl SimBeacon {
    pub fn new(world: SimWorld) -> Self {
        Self {
            world,
            last_stamp: None,
        }
    }
}

impl Beacon for SimBeacon {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<BeaconReport>>, DeviceError> {
        let mut state = self.world.lock();
        state.advance_to(now);
        match state.faults.availability(FaultDevice::Beacon, now) {
            Availability::Error => return Err(injected_error(FaultDevice::Beacon, now)),
            Availability::Silent => return Ok(None),
            Availability::Normal => {}
        }
        Ok(Sampled::fresh(&state.beacon.latest, &mut self.last_stamp))
    }
}

#[cfg(test)]
mod tests {
    use crate::sim::test_support::{white_lake, world, zone};
    use crate::sim::SimWorld;

    #[test]
    fn heard_from_high_up_at_long_range() {
        let w = world(1);
        let mut beacon = w.open_beacon();
        let mut heard = 0;
        for k in 0..=1200 {
            let now = k as f64 * 0.1;
            if let Some(r) = beacon.read(now).expect("beacon ok") {
                heard += 1;
                // Still high: MSL altitude is ground + AGL.
                assert!(r.value.alt_m > 1230.0 + 2000.0, "{:?}", r.value);
            }
        }
        let t = w.truth();
        let dist = t.rover.distance(t.cansat);
        // Twice the ground range: only altitude makes this link work.
        assert!(dist > 600.0, "cansat only {dist:.0} m away");
        assert!((70..=110).contains(&heard), "heard {heard} of 121");
    }

    #[test]
    fn on_the_ground_only_within_a_few_hundred_metres() {
        let w = world(1);
        let mut beacon = w.open_beacon();
        let start = w.truth().rover;
        // The packet sent from the sky at t = 0 is not the point here.
        beacon.read(0.0).expect("ok");
        w.place_cansat(start.offset(0.3, 350.0));
        let heard = (1..=300)
            .filter(|k| beacon.read(*k as f64).expect("ok").is_some())
            .count();
        assert_eq!(heard, 0, "heard a grounded cansat 350 m away");
        w.place_cansat(start.offset(0.3, 250.0));
        let heard = (301..=600)
            .filter(|k| beacon.read(*k as f64).expect("ok").is_some())
            .count();
        assert!(heard > 150, "heard only {heard} of 300 at 250 m");
    }

    #[test]
    fn loses_about_the_configured_fraction_of_packets() {
        let mut s = white_lake();
        s.beacon.loss = 0.3;
        let w = SimWorld::new(&s, 4, zone());
        let start = w.truth().rover;
        w.place_cansat(start.offset(1.0, 50.0));
        let mut beacon = w.open_beacon();
        let mut packets = Vec::new();
        for k in 0..4000 {
            if let Some(r) = beacon.read(k as f64).expect("ok") {
                packets.push(r.value.packet.expect("counter"));
            }
        }
        let loss = 1.0 - packets.len() as f64 / 4000.0;
        println!("beacon loss {loss:.3}");
        assert!((0.27..0.33).contains(&loss), "loss {loss}");
        // Counters show the gaps to the receiver.
        assert!(packets.windows(2).all(|p| p[1] > p[0]));
        let t = w.truth();
        assert_eq!(t.beacon_packets_received as usize, packets.len());
        assert_eq!(t.beacon_packets_sent, 4000);
    }
}
