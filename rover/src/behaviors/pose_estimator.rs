//! pose_estimator: the rover's own position and heading from GPS and compass.
//!
//! The thesis's waypointAttract converted each GPS fix straight into UTM.
//! A single fix is off by a few metres (σ ≥ 2.5 m), too much for stopping
//! within 5 m of the flag, so this filter predicts the position from the
//! commanded motion between fixes and blends each fix in (an alpha-beta
//! filter whose beta term learns how far the commanded motion is off).
//! Heading comes from the compass plus a configured offset (magnetic
//! declination, grid convergence) and whatever `heading_check` learned,
//! or from the GPS course over ground while heading_check distrusts the
//! compass (thesis 4.1: a compass that reset itself mid-run).

use super::heading_check::{wrap, HeadingCheck, HeadingCheckConfig, HeadingSource};
use super::start_heading::{StartAction, StartHeading};
use crate::devices::{DriveCommand, Sensors};
use crate::geo::{bearing_deg_to_heading, Point, UtmZone};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PoseEstimatorConfig {
    /// Share of each fix's innovation taken into the position (0..1].
    pub alpha: f64,
    /// Share taken into the velocity correction, per second of fix interval.
    pub beta: f64,
    /// Without a fix for this long the position is no longer trusted.
    pub gps_timeout_s: f64,
    /// Without a compass reading for this long the heading is no longer trusted.
    pub compass_timeout_s: f64,
    /// Drive speed at command 1.0, metres per second (for the prediction).
    pub top_speed_mps: f64,
    /// Added to every compass bearing, degrees: true bearing = compass +
    /// offset (magnetic declination east-positive, minus grid convergence;
    /// about +13 at White Lake). heading_check learns what remains.
    pub compass_offset_deg: f64,
    /// The compass-versus-GPS-course consistency check.
    pub heading: HeadingCheckConfig,
}

impl Default for PoseEstimatorConfig {
    fn default() -> Self {
        Self {
            alpha: 0.25,
            beta: 0.02,
            gps_timeout_s: 3.0,
            compass_timeout_s: 2.0,
            top_speed_mps: 4.5,
            compass_offset_deg: 0.0,
            heading: HeadingCheckConfig::default(),
        }
    }
}

/// Where the rover thinks it is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pose {
    pub position: Point,
    /// Radians, 0 = East, counter-clockwise.
    pub heading: f64,
    /// Estimated ground speed, m/s.
    pub speed_mps: f64,
    /// Where dead reckoning alone puts the rover (the predicted motion,
    /// never pulled by a fix), in a frame of its own. Between two nearby
    /// places it is good to centimetres where the fixes are off by metres
    /// (multipath, a jump after an outage): the short game steers by it
    /// round the canopy. Over minutes it drifts.
    #[serde(skip)]
    pub odometry: Point,
}

#[derive(Debug, Clone)]
pub struct PoseEstimator {
    cfg: PoseEstimatorConfig,
    zone: UtmZone,
    position: Option<Point>,
    velocity_correction: (f64, f64),
    heading: Option<f64>,
    last_fix: Option<f64>,
    last_compass: Option<f64>,
    last_update: Option<f64>,
    speed_mps: f64,
    odometry: Point,
    heading_check: HeadingCheck,
    /// The compass against the surveyed start bearing, when there is one.
    start: Option<StartHeading>,
}

impl PoseEstimator {
    pub fn new(cfg: PoseEstimatorConfig, zone: UtmZone) -> Self {
        // heading_check works in math angles: a bearing offset turns the
        // other way.
        let heading_check = HeadingCheck::new(cfg.heading.clone(), -cfg.compass_offset_deg);
        Self {
            heading_check,
            cfg,
            zone,
            position: None,
            velocity_correction: (0.0, 0.0),
            heading: None,
            last_fix: None,
            last_compass: None,
            last_update: None,
            speed_mps: 0.0,
            odometry: Point::new(0.0, 0.0),
            start: None,
        }
    }

    /// The bearing the team surveyed the rover facing at the start (map
    /// bearing, degrees clockwise from north): the rover leaves only once
    /// the compass agrees with it, or after `start_hold_s` on it.
    pub fn set_start_bearing(&mut self, bearing_deg: f64) {
        let h = &self.cfg.heading;
        self.start = Some(StartHeading::new(
            bearing_deg_to_heading(bearing_deg),
            h.start_tolerance_deg,
            h.start_hold_s,
        ));
    }

    /// The start bearing check, when there is a surveyed bearing.
    pub fn start_check(&self) -> Option<&StartHeading> {
        self.start.as_ref()
    }

    /// The longest hold at the start, s.
    pub fn start_hold_s(&self) -> f64 {
        self.cfg.heading.start_hold_s
    }

    /// Whether the rover must stay at the start (its compass not yet
    /// checked against the surveyed bearing, or disagreeing with it).
    pub fn holding_at_start(&self) -> bool {
        self.start.as_ref().is_some_and(StartHeading::holds)
    }

    /// Updates from this tick's sensors and the drive command that was in
    /// force since the previous tick.
    pub fn update(&mut self, sensors: &Sensors, last_command: DriveCommand) {
        let now = sensors.now;
        let compass = sensors
            .compass
            .as_ref()
            .filter(|r| r.valid && r.value.bearing_deg.is_finite())
            .map(|c| (c.stamp, bearing_deg_to_heading(c.value.bearing_deg)));
        let new_fix = sensors
            .gps
            .as_ref()
            .filter(|r| r.valid && r.value.quality > 0)
            .filter(|r| self.last_fix.is_none_or(|t| r.stamp > t))
            .and_then(|r| {
                self.zone
                    .to_point(r.value.position)
                    .ok()
                    .map(|p| (r.stamp, p))
            });
        let heading = self.heading_check.update(
            now,
            compass.map(|c| c.1),
            new_fix,
            last_command.speed,
            last_command.turn,
        );
        let heading = match self.start.as_mut() {
            Some(check) => {
                let offset = self.heading_check.offset_deg().to_radians();
                let corrected = compass.map(|c| wrap(c.1 + offset));
                match check.update(now, corrected, last_command != DriveCommand::STOP) {
                    StartAction::DistrustWith(h) => {
                        self.heading_check.distrust_with(
                            now,
                            "compass disagrees with the surveyed start bearing",
                            h,
                        );
                        Some(h)
                    }
                    StartAction::None => heading,
                }
            }
            None => heading,
        };
        if let Some(h) = heading {
            self.heading = Some(h);
            self.last_compass = Some(match self.heading_check.source() {
                HeadingSource::Compass => compass.map_or(now, |c| c.0),
                HeadingSource::GpsCourse => now,
            });
        }
        let dt = self.last_update.map_or(0.0, |t| (now - t).max(0.0));
        self.last_update = Some(now);
        // Predict from the commanded motion along the compass heading.
        // The learned correction stands for slip and calibration error, which
        // exist only while the wheels turn: it scales with the command, so a
        // stopped rover's estimate does not drift.
        let moving = last_command.speed.abs().min(1.0);
        if let (Some(p), Some(h)) = (self.position.as_mut(), self.heading) {
            let v = last_command.speed * self.cfg.top_speed_mps;
            let (cx, cy) = self.velocity_correction;
            let (vx, vy) = (v * h.cos() + cx * moving, v * h.sin() + cy * moving);
            p.x += vx * dt;
            p.y += vy * dt;
            self.odometry.x += vx * dt;
            self.odometry.y += vy * dt;
            self.speed_mps = vx.hypot(vy);
        }
        let Some(fix) = sensors
            .gps
            .as_ref()
            .filter(|r| r.valid && r.value.quality > 0)
        else {
            return;
        };
        let measured = match self.zone.to_point(fix.value.position) {
            Ok(p) => p,
            Err(e) => {
                tracing::warn!(target: "pose_estimator", error = %e, "GPS fix refused");
                return;
            }
        };
        let fix_dt = self.last_fix.map(|t| fix.stamp - t);
        self.last_fix = Some(fix.stamp);
        match (self.position.as_mut(), fix_dt) {
            (Some(p), Some(fix_dt)) if fix_dt > 0.0 && fix_dt < self.cfg.gps_timeout_s => {
                let (rx, ry) = (measured.x - p.x, measured.y - p.y);
                // Nearly stopped, the prediction is near perfect: average
                // fixes over a longer window.
                let alpha = if moving < 0.2 {
                    self.cfg.alpha * 0.4
                } else {
                    self.cfg.alpha
                };
                p.x += alpha * rx;
                p.y += alpha * ry;
                let (cx, cy) = &mut self.velocity_correction;
                *cx += self.cfg.beta * moving * rx / fix_dt;
                *cy += self.cfg.beta * moving * ry / fix_dt;
                // The correction stands for slip and calibration error, never
                // for more than a fraction of top speed.
                let limit = 0.3 * self.cfg.top_speed_mps;
                *cx = cx.clamp(-limit, limit);
                *cy = cy.clamp(-limit, limit);
            }
            _ => {
                // First fix, or after an outage: start over from the fix.
                tracing::info!(target: "pose_estimator", x = measured.x, y = measured.y, "position (re)initialised from GPS");
                self.position = Some(measured);
                self.velocity_correction = (0.0, 0.0);
            }
        }
    }

    /// The current pose, when both position and heading are fresh enough.
    pub fn pose(&self, now: f64) -> Option<Pose> {
        let fresh_fix = self
            .last_fix
            .is_some_and(|t| now - t <= self.cfg.gps_timeout_s);
        let fresh_heading = self
            .last_compass
            .is_some_and(|t| now - t <= self.cfg.compass_timeout_s);
        match (self.position, self.heading) {
            (Some(position), Some(heading)) if fresh_fix && fresh_heading => Some(Pose {
                position,
                heading,
                speed_mps: self.speed_mps,
                odometry: self.odometry,
            }),
            _ => None,
        }
    }

    /// Where the heading comes from.
    pub fn heading_source(&self) -> HeadingSource {
        self.heading_check.source()
    }

    /// The compass bearing offset in use, degrees (configured plus learned).
    pub fn compass_offset_deg(&self) -> f64 {
        -self.heading_check.offset_deg()
    }

    /// The turn limit while the compass is distrusted (slow-turn policy).
    pub fn turn_limit(&self) -> Option<f64> {
        self.heading_check.turn_limit()
    }

    /// Why there is no pose, for telemetry and logs.
    pub fn state(&self, now: f64) -> &'static str {
        if self.pose(now).is_some() {
            "GOOD"
        } else if self.position.is_none() || self.heading.is_none() {
            "NONE"
        } else {
            "STALE"
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::{CompassReading, GpsFix, Reading};
    use crate::geo::LatLon;
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, Normal};

    const ZONE: UtmZone = UtmZone {
        number: 11,
        letter: 'S',
    };

    fn sensors(now: f64, fix: Option<Point>, bearing: Option<f64>) -> Sensors {
        Sensors {
            now,
            gps: fix.map(|p| {
                let ll = ZONE.to_lat_lon(p).expect("in zone");
                Reading::valid(
                    GpsFix {
                        position: ll,
                        alt_m: 1200.0,
                        quality: 1,
                        sats: 8,
                        hdop: 1.0,
                    },
                    now,
                )
            }),
            compass: bearing.map(|b| Reading::valid(CompassReading { bearing_deg: b }, now)),
            ..Sensors::default()
        }
    }

    #[test]
    fn no_pose_without_both_gps_and_compass() {
        let mut est = PoseEstimator::new(PoseEstimatorConfig::default(), ZONE);
        let origin = ZONE
            .to_point(LatLon::new(39.79, -119.97))
            .expect("converts");
        est.update(&sensors(0.0, Some(origin), None), DriveCommand::STOP);
        assert!(est.pose(0.0).is_none());
        assert_eq!(est.state(0.0), "NONE");
        est.update(&sensors(0.1, None, Some(0.0)), DriveCommand::STOP);
        let pose = est.pose(0.1).expect("pose");
        assert!(
            (pose.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-9,
            "north is pi/2"
        );
        // A GPS outage makes the pose stale.
        est.update(&sensors(5.0, None, Some(0.0)), DriveCommand::STOP);
        assert!(est.pose(5.0).is_none());
        assert_eq!(est.state(5.0), "STALE");
    }

    #[test]
    fn filtering_a_stationary_rover_beats_a_single_fix() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let noise = Normal::new(0.0, 2.5).expect("valid sigma");
        let truth = ZONE
            .to_point(LatLon::new(39.79, -119.97))
            .expect("converts");
        let mut est = PoseEstimator::new(PoseEstimatorConfig::default(), ZONE);
        let mut errs = Vec::new();
        for i in 0..600 {
            let t = i as f64 * 0.1;
            let fix = (i % 5 == 0).then(|| {
                Point::new(
                    truth.x + noise.sample(&mut rng),
                    truth.y + noise.sample(&mut rng),
                )
            });
            est.update(
                &sensors(t, fix, Some(rng.random_range(-1.0..1.0))),
                DriveCommand::STOP,
            );
            if t > 20.0 {
                errs.push(est.pose(t).expect("pose").position.distance(truth));
            }
        }
        let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
        // A single fix has an RMS radial error of 2.5 * sqrt(2) = 3.5 m.
        assert!(rms < 2.0, "filtered rms {rms}");
    }
}
