//! descent_wind: the surface wind, read off the CanSat's drift under its
//! parachute (issue 12: "the wind estimated from the CanSat's drift during
//! its descent").
//!
//! A parachute drifts with the air, so the beacon's horizontal velocity
//! while it falls is the wind at its height. The rover has no anemometer;
//! this is the one wind reading it gets, and the one that matters for the
//! pickup: a canopy that lands pulls away from the can and lies downwind of
//! it (thesis 4.2: the 2007 rover drove to the canopy and grabbed at
//! fabric). The estimate is a least-squares fit of position against time
//! over the last `window_s` of reports taken below `max_alt_agl_m` (the air
//! near the ground, not the jet stream) and above `min_alt_agl_m` (not yet
//! landed: a landed beacon only shows its noise). It is kept once the
//! CanSat has landed, since nothing later can improve it.

use super::waypoint_tracker::BeaconEstimate;
use crate::geo::Point;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct DescentWindConfig {
    /// Reports above this height above ground are left out, m.
    pub max_alt_agl_m: f64,
    /// Reports below this height count as landed and are left out, m.
    pub min_alt_agl_m: f64,
    /// The fit covers this much of the latest descent, s.
    pub window_s: f64,
    /// The least number of reports for a fit.
    pub min_reports: usize,
    /// Slower drift than this gives no direction (the canopy lies anyhow).
    pub min_speed_mps: f64,
}

impl Default for DescentWindConfig {
    fn default() -> Self {
        Self {
            max_alt_agl_m: 2000.0,
            min_alt_agl_m: 30.0,
            window_s: 300.0,
            min_reports: 12,
            min_speed_mps: 0.5,
        }
    }
}

/// The wind the descent showed: velocity the air carries things with,
/// mission frame (x East, y North), m/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WindEstimate {
    pub east_mps: f64,
    pub north_mps: f64,
    /// Reports the fit used.
    pub reports: usize,
}

impl WindEstimate {
    pub fn speed_mps(&self) -> f64 {
        self.east_mps.hypot(self.north_mps)
    }

    /// Heading (radians, internal convention) the wind blows toward.
    pub fn downwind_heading(&self) -> f64 {
        self.north_mps.atan2(self.east_mps)
    }
}

#[derive(Debug, Clone)]
pub struct DescentWind {
    cfg: DescentWindConfig,
    /// (stamp, position) of airborne reports inside the window.
    reports: VecDeque<(f64, Point)>,
    last_stamp: Option<f64>,
    estimate: Option<WindEstimate>,
}

impl DescentWind {
    pub fn new(cfg: DescentWindConfig) -> Self {
        Self {
            cfg,
            reports: VecDeque::new(),
            last_stamp: None,
            estimate: None,
        }
    }

    /// The wind, once enough of the descent was seen and it blew hard
    /// enough to have a direction.
    pub fn estimate(&self) -> Option<WindEstimate> {
        self.estimate
            .filter(|w| w.speed_mps() >= self.cfg.min_speed_mps)
    }

    /// Takes the tracker's latest accepted report (the same one again is
    /// ignored, so this can run every tick).
    pub fn observe(&mut self, latest: Option<BeaconEstimate>) {
        let Some(e) = latest else { return };
        if self.last_stamp.is_some_and(|s| e.stamp <= s) {
            return;
        }
        self.last_stamp = Some(e.stamp);
        if e.alt_agl_m > self.cfg.max_alt_agl_m || e.alt_agl_m < self.cfg.min_alt_agl_m {
            return;
        }
        self.reports.push_back((e.stamp, e.position));
        while self
            .reports
            .front()
            .is_some_and(|&(t, _)| e.stamp - t > self.cfg.window_s)
        {
            self.reports.pop_front();
        }
        if let Some(fit) = self.fit() {
            self.estimate = Some(fit);
        }
    }

    /// Least-squares slope of x and y against time.
    fn fit(&self) -> Option<WindEstimate> {
        let n = self.reports.len();
        if n < self.cfg.min_reports.max(2) {
            return None;
        }
        let nf = n as f64;
        let (mut st, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for &(t, p) in &self.reports {
            st += t;
            sx += p.x;
            sy += p.y;
        }
        let (mt, mx, my) = (st / nf, sx / nf, sy / nf);
        let (mut stt, mut stx, mut sty) = (0.0, 0.0, 0.0);
        for &(t, p) in &self.reports {
            let dt = t - mt;
            stt += dt * dt;
            stx += dt * (p.x - mx);
            sty += dt * (p.y - my);
        }
        if stt <= 1e-9 {
            return None;
        }
        Some(WindEstimate {
            east_mps: stx / stt,
            north_mps: sty / stt,
            reports: n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behaviors::waypoint_tracker::report;

    #[test]
    fn a_drift_to_the_north_east_is_found_through_noise() {
        let mut w = DescentWind::new(DescentWindConfig::default());
        // 3 m/s toward the north-east, falling 5 m/s from 1000 m, with
        // +-1.5 m of deterministic "noise".
        for i in 0..190 {
            let t = f64::from(i);
            let noise = 1.5 * ((t * 1.7).sin());
            let (v, alt) = (3.0 / 2f64.sqrt(), 1000.0 - 5.0 * t);
            w.observe(report(t, v * t + noise, v * t - noise, alt));
        }
        let e = w.estimate().expect("a fit after 190 reports");
        assert!((e.speed_mps() - 3.0).abs() < 0.1, "{e:?}");
        let heading_deg = e.downwind_heading().to_degrees();
        assert!((heading_deg - 45.0).abs() < 2.0, "{heading_deg}");
    }

    #[test]
    fn landed_and_high_reports_are_left_out_and_calm_gives_no_direction() {
        let mut w = DescentWind::new(DescentWindConfig::default());
        // Landed: the beacon sits still; its reports say nothing of wind.
        for i in 0..50 {
            w.observe(report(f64::from(i), 100.0, 0.0, 0.0));
        }
        assert_eq!(w.estimate(), None);
        // Calm descent: a fit, but too slow to give a direction.
        let mut calm = DescentWind::new(DescentWindConfig::default());
        for i in 0..50 {
            let t = f64::from(i);
            calm.observe(report(t, 0.1 * t, 0.0, 500.0 - 5.0 * t));
        }
        assert_eq!(calm.estimate(), None);
        // The same report twice counts once.
        let mut twice = DescentWind::new(DescentWindConfig::default());
        twice.observe(report(1.0, 0.0, 0.0, 500.0));
        twice.observe(report(1.0, 0.0, 0.0, 500.0));
        assert_eq!(twice.reports.len(), 1);
    }
}
