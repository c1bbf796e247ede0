//! landing_forecast: where the falling CanSat will land, from its beacon's
//! latest reports (issue 12: the rover leaves the start during the descent
//! instead of waiting ten minutes for it).
//!
//! Over the last `WINDOW_S` of reports, a least-squares line of east, north
//! and altitude against time gives the drift and the sink rate; the landing
//! is where the drift carries the CanSat in the time the sink rate needs to
//! bring it down. The forecast is only as good as the wind below the
//! CanSat is like the wind at it, so it carries the time still to fall: the
//! controller trusts it less the longer that is. With too few reports, or
//! no measurable sink, the forecast is the point under the CanSat.

use super::waypoint_tracker::BeaconEstimate;
use crate::geo::Point;
use std::collections::VecDeque;

/// The fit covers this much of the latest descent, s.
const WINDOW_S: f64 = 60.0;
/// The least number of reports for a fit.
const MIN_REPORTS: usize = 8;
/// A slower sink than this gives no time to landing (a landed beacon).
const MIN_SINK_MPS: f64 = 0.5;
/// Forecasts farther ahead than this are cut to it (a sink misread from a
/// few noisy reports would otherwise throw the point kilometres), s.
const MAX_AHEAD_S: f64 = 1800.0;

/// Where and when the CanSat is forecast to land.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forecast {
    pub landing: Point,
    /// Time still to fall from the last report, s (0 without a fit).
    pub seconds_ahead: f64,
}

#[derive(Debug, Clone, Default)]
pub struct LandingForecast {
    /// (stamp, position, altitude above ground) inside the window.
    reports: VecDeque<(f64, Point, f64)>,
    forecast: Option<Forecast>,
}

impl LandingForecast {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn forecast(&self) -> Option<Forecast> {
        self.forecast
    }

    /// Takes the tracker's latest accepted report (the same one again is
    /// ignored, so this can run every tick).
    pub fn observe(&mut self, latest: Option<BeaconEstimate>) {
        let Some(e) = latest else { return };
        if self.reports.back().is_some_and(|&(t, _, _)| e.stamp <= t) {
            return;
        }
        self.reports.push_back((e.stamp, e.position, e.alt_agl_m));
        while self
            .reports
            .front()
            .is_some_and(|&(t, _, _)| e.stamp - t > WINDOW_S)
        {
            self.reports.pop_front();
        }
        self.forecast = Some(self.fit().unwrap_or(Forecast {
            landing: e.position,
            seconds_ahead: 0.0,
        }));
    }

    /// The least-squares lines, evaluated at the last report and carried
    /// down to the ground.
    fn fit(&self) -> Option<Forecast> {
        let n = self.reports.len();
        if n < MIN_REPORTS {
            return None;
        }
        let nf = n as f64;
        let mean =
            |f: &dyn Fn(&(f64, Point, f64)) -> f64| self.reports.iter().map(f).sum::<f64>() / nf;
        let mt = mean(&|r| r.0);
        let (mx, my, ma) = (mean(&|r| r.1.x), mean(&|r| r.1.y), mean(&|r| r.2));
        let (mut stt, mut stx, mut sty, mut sta) = (0.0, 0.0, 0.0, 0.0);
        for &(t, p, a) in &self.reports {
            let dt = t - mt;
            stt += dt * dt;
            stx += dt * (p.x - mx);
            sty += dt * (p.y - my);
            sta += dt * (a - ma);
        }
        if stt <= 1e-9 {
            return None;
        }
        let (vx, vy, sink) = (stx / stt, sty / stt, -sta / stt);
        if sink < MIN_SINK_MPS {
            return None;
        }
        let last_t = self.reports.back()?.0;
        let dt = last_t - mt;
        let alt_now = (ma - sink * dt).max(0.0);
        let ahead = (alt_now / sink).min(MAX_AHEAD_S);
        Some(Forecast {
            landing: Point::new(mx + vx * (dt + ahead), my + vy * (dt + ahead)),
            seconds_ahead: ahead,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behaviors::waypoint_tracker::report;

    #[test]
    fn a_steady_drift_is_carried_down_to_its_landing() {
        let mut f = LandingForecast::new();
        // 8 m/s toward the east, 5 m/s sink from 3000 m: lands at t = 600
        // s, 4800 m east. Reports for the first 100 s, with a metre and a
        // half of deterministic "noise".
        for i in 0..100 {
            let t = f64::from(i);
            let noise = 1.5 * (t * 1.7).sin();
            f.observe(report(t, 8.0 * t + noise, noise, 3000.0 - 5.0 * t));
        }
        let fc = f.forecast().expect("a forecast");
        assert!((fc.seconds_ahead - 501.0).abs() < 10.0, "{fc:?}");
        assert!((fc.landing.x - 4800.0).abs() < 80.0, "{fc:?}");
        assert!(fc.landing.y.abs() < 30.0, "{fc:?}");
    }

    #[test]
    fn too_few_reports_or_no_sink_give_the_point_under_the_cansat() {
        let mut f = LandingForecast::new();
        assert_eq!(f.forecast(), None);
        for i in 0..3 {
            f.observe(report(f64::from(i), 10.0, 20.0, 500.0 - 5.0 * f64::from(i)));
        }
        let fc = f.forecast().expect("a forecast");
        assert_eq!(fc.landing, Point::new(10.0, 20.0));
        assert_eq!(fc.seconds_ahead, 0.0);
        // Landed: the beacon sits on the ground, no sink.
        let mut landed = LandingForecast::new();
        for i in 0..30 {
            landed.observe(report(f64::from(i), 5.0, 5.0, 0.0));
        }
        assert_eq!(
            landed.forecast().map(|f| (f.landing, f.seconds_ahead)),
            Some((Point::new(5.0, 5.0), 0.0))
        );
        // The same report twice counts once.
        landed.observe(report(29.0, 99.0, 99.0, 0.0));
        assert_eq!(landed.reports.len(), 30);
    }
}
