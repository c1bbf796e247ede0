//! The simulated ultrasonic array: a fan of transducers on the rover's nose,
//! each a cone of rays cast against the scenario's round obstacles; the
//! nearest echo in the cone is the reading, nothing heard reads max range.

use super::faults::{injected_error, Availability};
use super::rng::normal;
use super::rover_dynamics::Circle;
use super::scenario::{FaultDevice, SonarParams};
use super::world::{Sampled, Schedule};
use super::SimWorld;
use crate::devices::{DeviceError, MissionTime, Reading, Sonar, SonarScan};
use crate::geo::Point;
use rand_chacha::ChaCha8Rng;

/// Rays per transducer cone: enough that a 0.3 m cone at 6 m is not missed.
const RAYS_PER_BEAM: usize = 7;

#[derive(Debug, Clone)]
pub struct SonarModel {
    params: SonarParams,
    rng: ChaCha8Rng,
    angles: Vec<f64>,
    pub schedule: Schedule,
    pub latest: Option<Sampled<SonarScan>>,
}

impl SonarModel {
    pub fn new(params: SonarParams, rng: ChaCha8Rng) -> Self {
        let n = params.transducers as usize;
        let centre = (n as f64 - 1.0) / 2.0;
        // Symmetric about the centre line, left positive.
        let angles = (0..n)
            .map(|i| ((i as f64 - centre) * params.spacing_deg).to_radians())
            .collect();
        Self {
            params,
            rng,
            angles,
            schedule: Schedule::new(params.rate_hz),
            latest: None,
        }
    }

    /// One scan from a rover at `origin` facing `heading`.
    pub fn sample(&mut self, t: f64, origin: Point, heading: f64, obstacles: &[Circle]) {
        let p = self.params;
        let half_arc = p.arc_deg.to_radians() / 2.0;
        let mut ranges = Vec::with_capacity(self.angles.len());
        for &angle in &self.angles {
            let mut nearest = p.max_range_m;
            for k in 0..RAYS_PER_BEAM {
                let f = k as f64 / (RAYS_PER_BEAM - 1) as f64;
                let dir = heading + angle - half_arc + 2.0 * half_arc * f;
                for o in obstacles {
                    if let Some(d) = ray_circle(origin, dir, *o) {
                        nearest = nearest.min(d);
                    }
                }
            }
            let noise = normal(&mut self.rng, p.noise_sigma_m);
            let range = if nearest < p.max_range_m {
                (nearest + noise).clamp(0.0, p.max_range_m)
            } else {
                p.max_range_m
            };
            ranges.push(Some(range));
        }
        self.latest = Some(Sampled {
            stamp: t,
            value: SonarScan {
                angles: self.angles.clone(),
                ranges,
                max_range_m: p.max_range_m,
            },
        });
    }
}

/// Distance along the ray from `origin` heading `dir` to the circle, if it
/// is hit ahead; zero when the origin is inside it.
pub fn ray_circle(origin: Point, dir: f64, c: Circle) -> Option<f64> {
    let (dx, dy) = (dir.cos(), dir.sin());
    let (fx, fy) = (origin.x - c.centre.x, origin.y - c.centre.y);
    let b = fx * dx + fy * dy;
    let cc = fx * fx + fy * fy - c.radius * c.radius;
    if cc <= 0.0 {
        return Some(0.0);
    }
    let disc = b * b - cc;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t >= 0.0).then_some(t)
}

#[derive(Debug)]
pub struct SimSonar {
    world: SimWorld,
    last_stamp: Option<f64>,
}

impl SimSonar {
    pub fn new(world: SimWorld) -> Self {
        Self {
            world,
            last_stamp: None,
        }
    }
}

impl Sonar for SimSonar {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<SonarScan>>, DeviceError> {
        let mut state = self.world.lock();
        state.advance_to(now);
        match state.faults.availability(FaultDevice::Sonar, now) {
            Availability::Error => return Err(injected_error(FaultDevice::Sonar, now)),
            Availability::Silent => return Ok(None),
            Availability::Normal => {}
        }
        Ok(Sampled::fresh(&state.sonar.latest, &mut self.last_stamp))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rng::{stream, Stream};

    #[test]
    fn ray_hits_the_near_side_of_a_circle() {
        let c = Circle {
            centre: Point::new(5.0, 0.0),
            radius: 1.0,
        };
        let d = ray_circle(Point::new(0.0, 0.0), 0.0, c).expect("hit");
        assert!((d - 4.0).abs() < 1e-12);
        assert!(ray_circle(Point::new(0.0, 0.0), std::f64::consts::PI, c).is_none());
        assert!(ray_circle(Point::new(0.0, 0.0), 1.0, c).is_none());
    }

    #[test]
    fn scan_sees_an_obstacle_ahead_in_the_middle_beams_only() {
        let mut m = SonarModel::new(SonarParams::default(), stream(1, Stream::Sonar));
        // Facing North, a cone 3 m ahead.
        let cone = Circle {
            centre: Point::new(0.0, 3.0),
            radius: 0.2,
        };
        m.sample(
            0.0,
            Point::new(0.0, 0.0),
            std::f64::consts::FRAC_PI_2,
            &[cone],
        );
        let scan = m.latest.expect("scanned").value;
        assert_eq!(scan.angles.len(), 8);
        assert!((scan.angles[7].to_degrees() - 52.5).abs() < 1e-9);
        let r: Vec<f64> = scan.ranges.iter().map(|r| r.expect("no error")).collect();
        assert!(
            (r[3] - 2.8).abs() < 0.1 && (r[4] - 2.8).abs() < 0.1,
            "{r:?}"
        );
        for i in [0, 1, 6, 7] {
            assert_eq!(r[i], 6.0, "beam {i} should hear nothing: {r:?}");
        }
    }

    #[test]
    fn world_sonar_sees_a_scenario_rock_ahead_and_fails_on_a_fault() {
        use crate::sim::scenario::{Fault, FaultDevice, FaultKind, Obstacle};
        use crate::sim::test_support::{white_lake, zone};
        use crate::sim::SimWorld;
        let mut s = white_lake();
        // A rock 4 m north of the start; the rover starts facing North.
        s.obstacles = vec![Obstacle {
            lat: s.start.lat + 4.0 / 111_000.0,
            lon: s.start.lon,
            radius_m: 0.5,
        }];
        s.faults = vec![Fault {
            device: FaultDevice::Sonar,
            at_s: 5.0,
            duration_s: None,
            kind: FaultKind::Error,
            value_deg: None,
        }];
        let w = SimWorld::new(&s, 1, zone());
        let mut sonar = w.open_sonar();
        let scan = sonar.read(0.5).expect("ok").expect("a scan").value;
        let ahead = scan.ranges[3].expect("ok").min(scan.ranges[4].expect("ok"));
        assert!((ahead - 3.5).abs() < 0.15, "{:?}", scan.ranges);
        assert_eq!(scan.ranges[0], Some(6.0));
        assert!(sonar.read(5.0).is_err());
    }
}
