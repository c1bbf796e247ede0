//! The simulated compass: the rover's true heading as a bearing (0 = North,
//! clockwise, degrees) with noise, an optional fixed calibration offset, and
//! the scenario's stuck/bias faults.

use super::faults::{injected_error, Availability};
use super::rng::normal;
use super::scenario::{CompassParams, FaultDevice};
use super::world::{Sampled, Schedule};
use super::SimWorld;
use crate::devices::{Compass, CompassReading, DeviceError, MissionTime, Reading};
use crate::geo::heading_to_bearing_deg;
use rand_chacha::ChaCha8Rng;

#[derive(Debug, Clone)]
pub struct CompassModel {
    params: CompassParams,
    rng: ChaCha8Rng,
    pub schedule: Schedule,
    pub latest: Option<Sampled<CompassReading>>,
}

impl CompassModel {
    pub fn new(params: CompassParams, rng: ChaCha8Rng) -> Self {
        Self {
            params,
            rng,
            schedule: Schedule::new(params.rate_hz),
            latest: None,
        }
    }

    /// Reads the heading (radians, 0 = East, CCW) at `t`. `extra_bias_deg`
    /// comes from bias faults; `stuck` repeats the last value.
    pub fn sample(&mut self, t: f64, heading: f64, extra_bias_deg: f64, stuck: bool) {
        let noise = normal(&mut self.rng, self.params.noise_sigma_deg);
        if stuck {
            if let Some(last) = &mut self.latest {
                last.stamp = t;
                return;
            }
        }
        let bearing =
            heading_to_bearing_deg(heading) + self.params.bias_deg + extra_bias_deg + noise;
        self.latest = Some(Sampled {
            stamp: t,
            value: CompassReading {
                bearing_deg: bearing.rem_euclid(360.0),
            },
        });
    }
}

#[derive(Debug)]
pub struct SimCompass {
    world: SimWorld,
    last_stamp: Option<f64>,
}

impl SimCompass {
    pub fn new(world: SimWorld) -> Self {
        Self {
            world,
            last_stamp: None,
        }
    }
}

impl Compass for SimCompass {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<CompassReading>>, DeviceError> {
        let mut state = self.world.lock();
        state.advance_to(now);
        match state.faults.availability(FaultDevice::Compass, now) {
            Availability::Error => return Err(injected_error(FaultDevice::Compass, now)),
            Availability::Silent => return Ok(None),
            Availability::Normal => {}
        }
        Ok(Sampled::fresh(&state.compass.latest, &mut self.last_stamp))
    }
}

#[cfg(test)]
mod tests {
    use crate::geo::wrap_angle;
    use crate::sim::test_support::{white_lake, world, zone};
    use crate::sim::SimWorld;

    fn bearing_errors(w: &SimWorld, secs: usize) -> Vec<f64> {
        let mut compass = w.open_compass();
        let truth = crate::geo::heading_to_bearing_deg(w.truth().heading);
        (0..secs * 10)
            .filter_map(|k| compass.read(k as f64 * 0.1).expect("compass ok"))
            .map(|r| wrap_angle((r.value.bearing_deg - truth).to_radians()).to_degrees())
            .collect()
    }

    #[test]
    fn reads_the_start_bearing_with_about_two_degrees_of_noise() {
        let e = bearing_errors(&world(2), 200);
        assert_eq!(e.len(), 2000);
        let n = e.len() as f64;
        let mean = e.iter().sum::<f64>() / n;
        let sd = (e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
        assert!(mean.abs() < 0.3, "mean {mean}");
        assert!((1.8..2.2).contains(&sd), "sd {sd}");
    }

    #[test]
    fn a_fixed_bias_offsets_every_reading() {
        let mut s = white_lake();
        s.compass.bias_deg = 15.0;
        s.compass.noise_sigma_deg = 0.0;
        let e = bearing_errors(&SimWorld::new(&s, 1, zone()), 5);
        assert!(e.iter().all(|x| (x - 15.0).abs() < 1e-9), "{e:?}");
    }
}
