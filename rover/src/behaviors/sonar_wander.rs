//! sonar_wander: a trajectory toward the largest open region of the sonar
//! array (thesis 3.2.2.1).
//!
//! Each transducer's reading is discrete: at or beyond `open_threshold_m` its
//! zone is open, otherwise occupied. The direction is the mean angle of the
//! largest run of adjacent open zones (equal runs: a random pick from the
//! run's seeded generator, so the rover does not get stuck and the same seed
//! gives the same run); the magnitude is the share of open zones. All zones
//! open: zero (nothing to avoid). Any transducer in error: zero (no safe
//! decision). No sonar at all: zero.

use crate::devices::Sensors;
use crate::geo::Vector2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SonarWanderConfig {
    /// A reading at or beyond this counts as "infinite": no obstacle.
    pub open_threshold_m: f64,
}

impl Default for SonarWanderConfig {
    fn default() -> Self {
        Self {
            open_threshold_m: 4.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum WanderState {
    /// No sonar data this tick.
    NoData,
    /// A transducer is in error.
    Error,
    /// Every zone open.
    Clear,
    /// Every zone occupied.
    Blocked,
    /// Steering toward an open region.
    Avoiding,
}

impl WanderState {
    pub fn name(self) -> &'static str {
        match self {
            WanderState::NoData => "NO_DATA",
            WanderState::Error => "ERROR",
            WanderState::Clear => "CLEAR",
            WanderState::Blocked => "BLOCKED",
            WanderState::Avoiding => "AVOIDING",
        }
    }
}

#[derive(Debug, Clone)]
pub struct SonarWander {
    cfg: SonarWanderConfig,
    rng: ChaCha8Rng,
    state: WanderState,
}

impl SonarWander {
    pub fn new(cfg: SonarWanderConfig, rng: ChaCha8Rng) -> Self {
        Self {
            cfg,
            rng,
            state: WanderState::NoData,
        }
    }

    pub fn state(&self) -> WanderState {
        self.state
    }

    pub fn update(&mut self, sensors: &Sensors) -> Vector2 {
        let Some(scan) = sensors.sonar.as_ref().filter(|r| r.valid) else {
            self.state = WanderState::NoData;
            return Vector2::ZERO;
        };
        let scan = &scan.value;
        if scan.ranges.is_empty() || scan.ranges.len() != scan.angles.len() {
            self.state = WanderState::Error;
            return Vector2::ZERO;
        }
        let mut open = Vec::with_capacity(scan.ranges.len());
        for r in &scan.ranges {
            match r {
                Some(r) if r.is_finite() || *r == f64::INFINITY => {
                    open.push(*r >= self.cfg.open_threshold_m)
                }
                _ => {
                    self.state = WanderState::Error;
                    return Vector2::ZERO;
                }
            }
        }
        let open_count = open.iter().filter(|o| **o).count();
        if open_count == open.len() {
            self.state = WanderState::Clear;
            return Vector2::ZERO;
        }
        if open_count == 0 {
            self.state = WanderState::Blocked;
            return Vector2::ZERO;
        }
        // Runs of adjacent open zones as (start, length), in angle order.
        let mut order: Vec<usize> = (0..open.len()).collect();
        order.sort_by(|a, b| scan.angles[*a].total_cmp(&scan.angles[*b]));
        let mut runs: Vec<(usize, usize)> = Vec::new();
        let mut i = 0;
        while i < order.len() {
            if open[order[i]] {
                let start = i;
                while i < order.len() && open[order[i]] {
                    i += 1;
                }
                runs.push((start, i - start));
            } else {
                i += 1;
            }
        }
        let best_len = runs.iter().map(|r| r.1).max().unwrap_or(0);
        let best: Vec<&(usize, usize)> = runs.iter().filter(|r| r.1 == best_len).collect();
        let pick = if best.len() > 1 {
            let k = self.rng.random_range(0..best.len());
            tracing::debug!(target: "sonar_wander", candidates = best.len(), picked = k, "equal open regions: random pick");
            best[k]
        } else {
            best[0]
        };
        let direction = order[pick.0..pick.0 + pick.1]
            .iter()
            .map(|&j| scan.angles[j])
            .sum::<f64>()
            / pick.1 as f64;
        self.state = WanderState::Avoiding;
        Vector2::new(open_count as f64 / open.len() as f64, direction)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::{Reading, SonarScan};
    use rand::SeedableRng;

    fn scan(ranges: &[Option<f64>]) -> Sensors {
        let n = ranges.len();
        let angles = (0..n)
            .map(|i| (i as f64 - (n as f64 - 1.0) / 2.0) * 0.25)
            .collect();
        Sensors {
            sonar: Some(Reading::valid(
                SonarScan {
                    angles,
                    ranges: ranges.to_vec(),
                    max_range_m: 6.0,
                },
                0.0,
            )),
            ..Sensors::default()
        }
    }

    fn wander(seed: u64) -> SonarWander {
        SonarWander::new(
            SonarWanderConfig::default(),
            ChaCha8Rng::seed_from_u64(seed),
        )
    }

    const FAR: Option<f64> = Some(6.0);
    const NEAR: Option<f64> = Some(1.0);

    #[test]
    fn zero_when_clear_in_error_or_absent() {
        let mut w = wander(1);
        assert_eq!(w.update(&scan(&[FAR; 8])), Vector2::ZERO);
        assert_eq!(w.state(), WanderState::Clear);
        assert_eq!(
            w.update(&scan(&[FAR, FAR, None, NEAR, FAR, FAR, FAR, FAR])),
            Vector2::ZERO
        );
        assert_eq!(w.state(), WanderState::Error);
        assert_eq!(w.update(&Sensors::default()), Vector2::ZERO);
        assert_eq!(w.state(), WanderState::NoData);
        assert_eq!(w.update(&scan(&[NEAR; 8])), Vector2::ZERO);
        assert_eq!(w.state(), WanderState::Blocked);
    }

    #[test]
    fn steers_to_the_centre_of_the_largest_open_region() {
        let mut w = wander(1);
        // Zones 0..=2 open (right side: negative angles), 3..=7 occupied but 6.
        let v = w.update(&scan(&[FAR, FAR, FAR, NEAR, NEAR, NEAR, FAR, NEAR]));
        let expected = (-0.875 + -0.625 + -0.375) / 3.0;
        assert!((v.direction - expected).abs() < 1e-12, "{}", v.direction);
        assert!(
            (v.magnitude - 4.0 / 8.0).abs() < 1e-12,
            "magnitude is the open share"
        );
    }

    #[test]
    fn equal_regions_are_picked_at_random_but_reproducibly() {
        let ranges = [FAR, FAR, NEAR, NEAR, NEAR, NEAR, FAR, FAR];
        let picks = |seed| {
            let mut w = wander(seed);
            (0..40)
                .map(|_| w.update(&scan(&ranges)).direction > 0.0)
                .collect::<Vec<bool>>()
        };
        let a = picks(3);
        assert_eq!(a, picks(3), "same seed, same choices");
        assert!(
            a.iter().any(|l| *l) && a.iter().any(|l| !*l),
            "both sides get picked"
        );
    }
}
