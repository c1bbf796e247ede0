//! The rover's simulated GPS: fixes at the configured rate, each the true
//! position plus white noise plus a slowly wandering bias (first-order
//! Gauss-Markov), reported as lat/lon like a real receiver.

use super::faults::{injected_error, Availability};
use super::rng::normal;
use super::scenario::{FaultDevice, GpsParams};
use super::world::{Sampled, Schedule};
use super::SimWorld;
use crate::devices::{DeviceError, Gps, GpsFix, MissionTime, Reading};
use crate::geo::{Point, UtmZone};
use rand_chacha::ChaCha8Rng;

/// The receiver's error model and its latest fix.
#[derive(Debug, Clone)]
pub struct GpsModel {
    params: GpsParams,
    rng: ChaCha8Rng,
    bias: (f64, f64),
    pub schedule: Schedule,
    pub latest: Option<Sampled<GpsFix>>,
}

impl GpsModel {
    pub fn new(params: GpsParams, mut rng: ChaCha8Rng) -> Self {
        // The bias starts from its stationary distribution: a receiver that
        // has been on for a while is already off by about a metre.
        let bias = (
            normal(&mut rng, params.bias_sigma_m),
            normal(&mut rng, params.bias_sigma_m),
        );
        Self {
            params,
            rng,
            bias,
            schedule: Schedule::new(params.rate_hz),
            latest: None,
        }
    }

    /// Takes a fix at `t` of the antenna at `truth`. When `stuck`, the noise
    /// is still drawn (keeping the stream aligned) but the last fix repeats.
    pub fn sample(&mut self, t: f64, truth: Point, ground_alt_m: f64, zone: UtmZone, stuck: bool) {
        let p = &self.params;
        let a = (-1.0 / (p.rate_hz * p.bias_tau_s)).exp();
        let s = p.bias_sigma_m * (1.0 - a * a).sqrt();
        self.bias.0 = self.bias.0 * a + normal(&mut self.rng, s);
        self.bias.1 = self.bias.1 * a + normal(&mut self.rng, s);
        let nx = normal(&mut self.rng, p.noise_sigma_m);
        let ny = normal(&mut self.rng, p.noise_sigma_m);
        // Vertical error of a consumer receiver is about 1.5x horizontal.
        let nz = normal(&mut self.rng, 1.5 * p.noise_sigma_m);
        if stuck {
            if let Some(last) = &mut self.latest {
                last.stamp = t;
                return;
            }
        }
        let measured = Point::new(truth.x + self.bias.0 + nx, truth.y + self.bias.1 + ny);
        match zone.to_lat_lon(measured) {
            Ok(position) => {
                self.latest = Some(Sampled {
                    stamp: t,
                    value: GpsFix {
                        position,
                        alt_m: ground_alt_m + nz,
                        quality: 1,
                        sats: 8,
                        hdop: 1.2,
                    },
                });
            }
            Err(e) => tracing::warn!(target: "sim", error = %e, "gps fix not convertible"),
        }
    }
}

/// A handle on the world's GPS, as the controller sees it.
#[derive(Debug)]
pub struct SimGps {
    world: SimWorld,
    last_stamp: Option<f64>,
}

impl SimGps {
    pub fn new(world: SimWorld) -> Self {
        Self {
            world,
            last_stamp: None,
        }
    }
}

impl Gps for SimGps {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<GpsFix>>, DeviceError> {
        let mut state = self.world.lock();
        state.advance_to(now);
        match state.faults.availability(FaultDevice::Gps, now) {
            Availability::Error => return Err(injected_error(FaultDevice::Gps, now)),
            Availability::Silent => return Ok(None),
            Availability::Normal => {}
        }
        Ok(Sampled::fresh(&state.gps.latest, &mut self.last_stamp))
    }
}
