//! The CanSat: released from the rocket at a release point and altitude,
//! it falls under its parachute at a near-constant rate and drifts with the
//! wind until it lands; then it lies on the lake bed until the arm picks it
//! up, after which it rides with the rover.

use super::rng::normal;
use super::scenario::CansatParams;
use crate::geo::Point;
use rand_chacha::ChaCha8Rng;

#[derive(Debug, Clone)]
pub struct Cansat {
    pub position: Point,
    pub alt_agl_m: f64,
    release_at_s: f64,
    /// This run's descent rate: the scenario's, varied per seed.
    pub descent_mps: f64,
    pub landed: bool,
    pub landed_at_s: Option<f64>,
    pub carried: bool,
}

impl Cansat {
    pub fn new(params: &CansatParams, release: Point, mut rng: ChaCha8Rng) -> Self {
        // Clamp the variation so a wild draw cannot make the chute fail.
        let factor = (1.0 + normal(&mut rng, params.descent_sigma)).clamp(0.7, 1.3);
        let alt = params.release_alt_agl_m;
        Self {
            position: release,
            alt_agl_m: alt,
            release_at_s: params.release_at_s,
            descent_mps: params.descent_mps * factor,
            landed: alt <= 0.0,
            landed_at_s: (alt <= 0.0).then_some(params.release_at_s),
            carried: false,
        }
    }

    /// Whether it has left the rocket at `t` (and so is transmitting).
    pub fn released(&self, t: f64) -> bool {
        t >= self.release_at_s
    }

    /// Advances by `dt` ending at `t`, under air velocity `wind` (east,
    /// north). `carrier` is the point it rides at when carried.
    pub fn step(&mut self, dt: f64, t: f64, wind: (f64, f64), carrier: Point) {
        if self.carried {
            self.position = carrier;
            return;
        }
        if self.landed || !self.released(t) {
            return;
        }
        let drop = self.descent_mps * dt;
        // On touchdown only the fraction of the step spent in the air drifts.
        let fraction = if drop >= self.alt_agl_m {
            self.alt_agl_m / drop
        } else {
            1.0
        };
        self.position.x += wind.0 * dt * fraction;
        self.position.y += wind.1 * dt * fraction;
        self.alt_agl_m -= drop * fraction;
        if fraction < 1.0 {
            self.alt_agl_m = 0.0;
            self.landed = true;
            self.landed_at_s = Some(t - dt * (1.0 - fraction));
            tracing::info!(target: "sim", x = self.position.x, y = self.position.y, t, "cansat landed");
        }
    }

    /// Put down by the arm at `at`: on the ground again, no longer carried.
    pub fn drop_at(&mut self, at: Point) {
        self.carried = false;
        self.landed = true;
        self.alt_agl_m = 0.0;
        self.position = at;
    }
}

#[cfg(test)]
mod tests {
    use crate::geo::{LatLon, Point};
    use crate::sim::test_support::{white_lake, world, zone};

    /// Runs a world until the CanSat lands; returns where and when.
    fn landing(seed: u64) -> (Point, f64) {
        let w = world(seed);
        let mut t = 0.0;
        while !w.truth().cansat_landed && t < 2000.0 {
            t += 10.0;
            w.step_to(t);
        }
        let truth = w.truth();
        assert!(truth.cansat_landed, "seed {seed} never landed");
        (
            truth.cansat,
            truth.cansat_landed_at_s.expect("landing time"),
        )
    }

    #[test]
    fn descent_takes_about_ten_minutes() {
        let s = white_lake();
        let w = world(1);
        w.step_to(100.0);
        let high = w.truth();
        assert!(!high.cansat_landed);
        let rate = (s.cansat.release_alt_agl_m - high.cansat_alt_agl_m) / 100.0;
        assert!((rate - 5.0).abs() < 0.5, "descent {rate} m/s");
        let (_, at) = landing(1);
        assert!((500.0..700.0).contains(&at), "landed after {at} s");
    }

    #[test]
    fn landing_points_spread_over_300_m_around_the_nominal_area() {
        let nominal = zone()
            .to_point(LatLon::new(39.7975, -119.9660))
            .expect("nominal converts");
        let points: Vec<Point> = (1..=20).map(|seed| landing(seed).0).collect();
        let spread = points
            .iter()
            .flat_map(|a| points.iter().map(move |b| a.distance(*b)))
            .fold(0.0, f64::max);
        let n = points.len() as f64;
        let centre = Point::new(
            points.iter().map(|p| p.x).sum::<f64>() / n,
            points.iter().map(|p| p.y).sum::<f64>() / n,
        );
        let far = points
            .iter()
            .filter(|p| p.distance(nominal) > 300.0)
            .count();
        let worst = points
            .iter()
            .map(|p| p.distance(nominal))
            .fold(0.0, f64::max);
        println!(
            "landing spread over seeds 1..=20: {spread:.0} m (max pairwise); mean landing {:.0} m from nominal; {far} of 20 beyond 300 m; furthest {worst:.0} m",
            centre.distance(nominal)
        );
        assert!(spread >= 300.0, "spread {spread:.0} m");
        assert!(
            centre.distance(nominal) < 100.0,
            "mean landing off by {:.0} m",
            centre.distance(nominal)
        );
        assert!(far <= 3, "{far} landings beyond 300 m of nominal");
    }
}
