//! waypoint_tracker: an "intelligent filter" over the CanSat's beacon
//! (thesis 3.2.2.1 and 3.2.2.4).
//!
//! Data states NONE -> TENTATIVE -> GOOD. The first valid report moves NONE
//! to TENTATIVE; in TENTATIVE reports are kept but withheld from the
//! controller, because a goal 1000 ft up is not reachable and will move by
//! the time it lands. GOOD comes on a timeout or once the altitude above
//! ground falls below a threshold, and never goes back (the CanSat cannot
//! climb). In GOOD stale data draws warnings; the estimate is always the
//! last known position. Beacon data is untrusted: reports that jump faster
//! than a falling CanSat can drift are refused.

use crate::devices::{BeaconReport, Reading, Sensors};
use crate::geo::{Point, UtmZone};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct WaypointTrackerConfig {
    /// Below this altitude above ground the data becomes GOOD.
    pub good_alt_agl_m: f64,
    /// TENTATIVE becomes GOOD this long after the first report regardless.
    pub tentative_timeout_s: f64,
    /// In GOOD, no report for this long draws a stale-data warning.
    pub stale_after_s: f64,
    /// Reports implying a horizontal speed above this are refused.
    pub max_plausible_speed_mps: f64,
    /// Reports more than this far below ground or above the release height are refused.
    pub min_alt_agl_m: f64,
    pub max_alt_agl_m: f64,
}

impl Default for WaypointTrackerConfig {
    fn default() -> Self {
        Self {
            good_alt_agl_m: 150.0,
            tentative_timeout_s: 900.0,
            stale_after_s: 30.0,
            max_plausible_speed_mps: 60.0,
            min_alt_agl_m: -100.0,
            max_alt_agl_m: 12_000.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum DataState {
    #[serde(rename = "NONE")]
    None,
    #[serde(rename = "TENTATIVE")]
    Tentative,
    #[serde(rename = "GOOD")]
    Good,
}

impl DataState {
    pub fn name(self) -> &'static str {
        match self {
            DataState::None => "NONE",
            DataState::Tentative => "TENTATIVE",
            DataState::Good => "GOOD",
        }
    }
}

/// The tracker's best knowledge of the CanSat.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BeaconEstimate {
    pub position: Point,
    pub alt_agl_m: f64,
    /// Mission time of the report it comes from.
    pub stamp: f64,
}

/// A beacon report at mission time `t`, `alt` m above the ground at (`x`,
/// `y`): what the tests of the behaviours that read the descent feed them.
#[cfg(test)]
pub(crate) fn report(t: f64, x: f64, y: f64, alt: f64) -> Option<BeaconEstimate> {
    Some(BeaconEstimate {
        position: Point::new(x, y),
        alt_agl_m: alt,
        stamp: t,
    })
}

#[derive(Debug, Clone)]
pub struct WaypointTracker {
    cfg: WaypointTrackerConfig,
    zone: UtmZone,
    ground_alt_m: f64,
    state: DataState,
    first_report_at: Option<f64>,
    last: Option<BeaconEstimate>,
    stale_warned: bool,
    refused: u64,
}

impl WaypointTracker {
    /// `ground_alt_m`: the field's elevation above sea level, to turn the
    /// beacon's GPS altitude into height above ground.
    pub fn new(cfg: WaypointTrackerConfig, zone: UtmZone, ground_alt_m: f64) -> Self {
        Self {
            cfg,
            zone,
            ground_alt_m,
            state: DataState::None,
            first_report_at: None,
            last: None,
            stale_warned: false,
            refused: 0,
        }
    }

    pub fn state(&self) -> DataState {
        self.state
    }

    pub fn config(&self) -> &WaypointTrackerConfig {
        &self.cfg
    }

    /// Mission time of the first valid report (TENTATIVE's start).
    pub fn first_report_at(&self) -> Option<f64> {
        self.first_report_at
    }

    /// Number of beacon reports refused as implausible.
    pub fn refused(&self) -> u64 {
        self.refused
    }

    /// The estimate the controller may use: only in GOOD.
    pub fn goal(&self) -> Option<BeaconEstimate> {
        (self.state == DataState::Good)
            .then_some(self.last)
            .flatten()
    }

    /// The last accepted report whatever the state (for telemetry).
    pub fn last_known(&self) -> Option<BeaconEstimate> {
        self.last
    }

    pub fn update(&mut self, sensors: &Sensors) {
        let now = sensors.now;
        if let Some(report) = sensors.beacon.as_ref().filter(|r| r.valid) {
            self.accept(report);
        }
        match self.state {
            DataState::Tentative => {
                let low = self
                    .last
                    .is_some_and(|e| e.alt_agl_m < self.cfg.good_alt_agl_m);
                let timed_out = self
                    .first_report_at
                    .is_some_and(|t| now - t >= self.cfg.tentative_timeout_s);
                if low || timed_out {
                    self.state = DataState::Good;
                    tracing::info!(
                        target: "waypoint_tracker",
                        reason = if low { "altitude below threshold" } else { "timeout" },
                        alt_agl_m = self.last.map(|e| e.alt_agl_m),
                        "TENTATIVE -> GOOD"
                    );
                }
            }
            DataState::Good => {
                let age = self.last.map_or(f64::INFINITY, |e| now - e.stamp);
                if age > self.cfg.stale_after_s && !self.stale_warned {
                    self.stale_warned = true;
                    tracing::warn!(target: "waypoint_tracker", age_s = age, "beacon data stale; using last known position");
                } else if age <= self.cfg.stale_after_s && self.stale_warned {
                    self.stale_warned = false;
                    tracing::info!(target: "waypoint_tracker", "beacon data fresh again");
                }
            }
            DataState::None => {}
        }
    }

    fn accept(&mut self, report: &Reading<BeaconReport>) {
        let BeaconReport {
            position, alt_m, ..
        } = report.value;
        let point = match self.zone.to_point(position) {
            Ok(p) => p,
            Err(e) => return self.refuse(&format!("position: {e}")),
        };
        let alt_agl_m = alt_m - self.ground_alt_m;
        if !alt_agl_m.is_finite()
            || alt_agl_m < self.cfg.min_alt_agl_m
            || alt_agl_m > self.cfg.max_alt_agl_m
        {
            return self.refuse(&format!("altitude {alt_m} m is implausible"));
        }
        if let Some(last) = self.last {
            let dt = report.stamp - last.stamp;
            if dt <= 0.0 {
                return self.refuse("report older than the last one");
            }
            let speed = point.distance(last.position) / dt;
            if speed > self.cfg.max_plausible_speed_mps {
                return self.refuse(&format!(
                    "jump of {:.0} m in {dt:.1} s",
                    point.distance(last.position)
                ));
            }
        }
        tracing::debug!(target: "waypoint_tracker", x = point.x, y = point.y, alt_agl_m, state = self.state.name(), "beacon report");
        self.last = Some(BeaconEstimate {
            position: point,
            alt_agl_m,
            stamp: report.stamp,
        });
        if self.state == DataState::None {
            self.state = DataState::Tentative;
            self.first_report_at = Some(report.stamp);
            tracing::info!(target: "waypoint_tracker", alt_agl_m, "NONE -> TENTATIVE on first valid report");
        }
    }

    fn refuse(&mut self, why: &str) {
        self.refused += 1;
        tracing::warn!(target: "waypoint_tracker", reason = why, "beacon report refused");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::LatLon;

    const ZONE: UtmZone = UtmZone {
        number: 11,
        letter: 'S',
    };
    const GROUND: f64 = 1200.0;

    fn at(now: f64, report: Option<(f64, f64, f64)>) -> Sensors {
        Sensors {
            now,
            beacon: report.map(|(lat, lon, agl)| {
                Reading::valid(
                    BeaconReport {
                        position: LatLon::new(lat, lon),
                        alt_m: GROUND + agl,
                        packet: None,
                    },
                    now,
                )
            }),
            ..Sensors::default()
        }
    }

    fn tracker() -> WaypointTracker {
        WaypointTracker::new(WaypointTrackerConfig::default(), ZONE, GROUND)
    }

    #[test]
    fn stays_none_without_data() {
        let mut t = tracker();
        for i in 0..100 {
            t.update(&at(i as f64, None));
        }
        assert_eq!(t.state(), DataState::None);
        assert!(t.goal().is_none() && t.last_known().is_none());
    }

    #[test]
    fn tentative_withholds_then_good_when_low() {
        let mut t = tracker();
        t.update(&at(0.0, Some((39.8, -119.96, 3000.0))));
        assert_eq!(t.state(), DataState::Tentative);
        assert!(t.goal().is_none(), "TENTATIVE data is withheld");
        assert!(t.last_known().is_some(), "but kept");
        t.update(&at(10.0, Some((39.8001, -119.96, 2950.0))));
        assert_eq!(t.state(), DataState::Tentative);
        t.update(&at(570.0, Some((39.801, -119.96, 140.0))));
        assert_eq!(t.state(), DataState::Good);
        let g = t.goal().expect("GOOD gives the estimate");
        assert!((g.alt_agl_m - 140.0).abs() < 1e-9);
    }

    #[test]
    fn tentative_times_out_into_good_and_good_never_goes_back() {
        let mut t = tracker();
        t.update(&at(0.0, Some((39.8, -119.96, 3000.0))));
        t.update(&at(899.0, None));
        assert_eq!(t.state(), DataState::Tentative);
        t.update(&at(900.0, None));
        assert_eq!(t.state(), DataState::Good);
        // Long silence: stays GOOD, reports the last known position.
        t.update(&at(5000.0, None));
        assert_eq!(t.state(), DataState::Good);
        assert_eq!(t.goal().expect("last known").stamp, 0.0);
    }

    #[test]
    fn implausible_reports_are_refused() {
        let mut t = tracker();
        t.update(&at(0.0, Some((39.8, -119.96, 100.0))));
        // 0.1 degree of latitude (11 km) in one second.
        t.update(&at(1.0, Some((39.9, -119.96, 95.0))));
        // Altitude far above any release.
        t.update(&at(2.0, Some((39.8, -119.96, 50_000.0))));
        assert_eq!(t.refused(), 2);
        assert_eq!(t.goal().expect("good").stamp, 0.0);
        // Invalid readings are ignored without counting as refusals.
        let mut s = at(3.0, Some((39.8, -119.96, 90.0)));
        if let Some(r) = s.beacon.as_mut() {
            r.valid = false;
        }
        t.update(&s);
        assert_eq!(t.goal().expect("good").stamp, 0.0);
    }

    #[test]
    fn best_estimate_follows_fresh_ground_reports_in_good() {
        let mut t = tracker();
        t.update(&at(0.0, Some((39.8, -119.96, 50.0))));
        assert_eq!(t.state(), DataState::Good);
        t.update(&at(100.0, Some((39.8002, -119.96, 0.0))));
        let g = t.goal().expect("good");
        assert_eq!(g.stamp, 100.0);
    }
}
