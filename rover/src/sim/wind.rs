//! The wind over the lake bed: a mean wind plus gusts, each horizontal axis
//! an Ornstein-Uhlenbeck process (mean-reverting random walk), so gusts last
//! about `gust_tau_s` and wander by about `gust_sigma_mps`. It only moves the
//! CanSat under its parachute; the rover is too heavy to care.

use super::rng::normal;
use super::scenario::WindParams;
use rand_chacha::ChaCha8Rng;

#[derive(Debug, Clone)]
pub struct Wind {
    mean: (f64, f64),
    sigma: f64,
    tau: f64,
    gust: (f64, f64),
    rng: ChaCha8Rng,
}

impl Wind {
    /// Gusts start from their stationary distribution, so the first minutes
    /// are as gusty as the rest.
    pub fn new(params: &WindParams, mut rng: ChaCha8Rng) -> Self {
        // Meteorological "from": the air moves towards from + 180 degrees.
        let toward = (params.from_deg + 180.0).to_radians();
        let mean = (
            params.speed_mps * toward.sin(),
            params.speed_mps * toward.cos(),
        );
        let gust = (
            normal(&mut rng, params.gust_sigma_mps),
            normal(&mut rng, params.gust_sigma_mps),
        );
        Self {
            mean,
            sigma: params.gust_sigma_mps,
            tau: params.gust_tau_s,
            gust,
            rng,
        }
    }

    /// Advances the gusts by `dt` with the exact OU transition, which stays
    /// correct whatever the step size.
    pub fn step(&mut self, dt: f64) {
        let a = (-dt / self.tau).exp();
        let s = self.sigma * (1.0 - a * a).sqrt();
        self.gust.0 = self.gust.0 * a + normal(&mut self.rng, s);
        self.gust.1 = self.gust.1 * a + normal(&mut self.rng, s);
    }

    /// Air velocity (east, north), m/s.
    pub fn velocity(&self) -> (f64, f64) {
        (self.mean.0 + self.gust.0, self.mean.1 + self.gust.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rng::{stream, Stream};

    #[test]
    fn mean_wind_blows_away_from_its_direction() {
        let p = WindParams {
            speed_mps: 4.0,
            from_deg: 270.0,
            gust_sigma_mps: 0.0,
            gust_tau_s: 60.0,
        };
        let w = Wind::new(&p, stream(1, Stream::Wind));
        let (e, n) = w.velocity();
        assert!((e - 4.0).abs() < 1e-9 && n.abs() < 1e-9, "{e},{n}");
    }

    #[test]
    fn gusts_have_the_configured_spread() {
        let p = WindParams {
            speed_mps: 0.0,
            from_deg: 0.0,
            gust_sigma_mps: 1.0,
            gust_tau_s: 10.0,
        };
        let mut w = Wind::new(&p, stream(2, Stream::Wind));
        let (mut sum2, mut n) = (0.0, 0.0);
        for _ in 0..200_000 {
            w.step(0.02);
            sum2 += w.velocity().0.powi(2);
            n += 1.0;
        }
        let sd = (sum2 / n).sqrt();
        assert!((0.8..1.2).contains(&sd), "gust sd {sd}");
    }
}
