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

    /// The white noise per axis, m.
    pub fn noise_sigma_m(&self) -> f64 {
        self.params.noise_sigma_m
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

#[cfg(test)]
mod tests {
    use crate::sim::test_support::{white_lake, world, zone};
    use crate::sim::SimWorld;

    #[test]
    fn fixes_come_at_the_rate_with_at_least_the_configured_noise() {
        let w = world(5);
        let mut gps = w.open_gps();
        let truth = w.truth().rover;
        let mut errors = Vec::new();
        let mut last_stamp = -1.0;
        // Long enough for the bias (tau 300 s) to show its full spread.
        for k in 0..=60_000 {
            let now = k as f64 * 0.1;
            if let Some(fix) = gps.read(now).expect("gps ok") {
                assert!(fix.stamp > last_stamp && fix.stamp <= now + 1e-9);
                last_stamp = fix.stamp;
                let p = zone().to_point(fix.value.position).expect("converts");
                errors.push((p.x - truth.x, p.y - truth.y));
                assert!((fix.value.alt_m - 1230.0).abs() < 20.0);
            }
        }
        // 2 Hz over 6000 s, the first fix at t = 0.
        assert_eq!(errors.len(), 12_001);
        let n = errors.len() as f64;
        let sd = |f: &dyn Fn(&(f64, f64)) -> f64| {
            let mean = errors.iter().map(f).sum::<f64>() / n;
            (errors.iter().map(|e| (f(e) - mean).powi(2)).sum::<f64>() / n).sqrt()
        };
        let (sd_x, sd_y) = (sd(&|e| e.0), sd(&|e| e.1));
        // Successive fixes share the bias: their difference is white noise only.
        let white = (errors
            .windows(2)
            .map(|p| (p[1].0 - p[0].0).powi(2) + (p[1].1 - p[0].1).powi(2))
            .sum::<f64>()
            / (4.0 * (n - 1.0)))
            .sqrt();
        println!("gps error sd: x {sd_x:.2} m, y {sd_y:.2} m; white part {white:.2} m");
        for sd in [sd_x, sd_y] {
            assert!((2.5..3.5).contains(&sd), "sd {sd}");
        }
        assert!((2.4..2.6).contains(&white), "white noise sd {white}");
    }

    #[test]
    fn rate_is_configurable() {
        let mut s = white_lake();
        s.gps.rate_hz = 5.0;
        let w = SimWorld::new(&s, 1, zone());
        let mut gps = w.open_gps();
        let count = (0..1000)
            .filter(|k| gps.read(*k as f64 * 0.1).expect("ok").is_some())
            .count();
        assert_eq!(count, 500);
    }
}
