//! Where the can lies beside its canopy, and how to come at it (issue 12,
//! thesis 4.2: the 2007 rover drove to the orange canopy and grabbed at
//! fabric while the grey can lay a metre or more upwind of it).
//!
//! A landed canopy pulls away from the can and lies downwind of it, up to a
//! few metres. The camera sees only the canopy; the wind seen in the
//! CanSat's descent (`descent_wind`) says which way the can lies from it.
//! So the short game, once the canopy is in sight and near, drives round to
//! a stand-off point upwind of it, turns to face it, and creeps toward it
//! along the wind line, grabbing at a fixed list of ranges from the canopy
//! (the farthest first, since once the rover has passed the can it is
//! behind the gripper). A sweep that finds nothing is followed by another
//! along a line turned to one side, then the other (the canopy's bearing
//! from the can wanders with the gusts).
//!
//! The range to the canopy comes from its apparent width (the canopy's
//! size is known; the width does not depend on the camera's tilt, which a
//! rover mount gets wrong by a degree or two); its bearing from the blob's
//! centroid. This file is geometry only: the short game runs the phases.

use crate::behaviors::camera_attract::TrackedBlob;
use crate::behaviors::pose_estimator::Pose;
use crate::geo::{wrap_angle, Point};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The `[approach]` section.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ApproachConfig {
    /// Come at the can from upwind of the canopy (false: drive at the
    /// canopy as the thesis did).
    pub upwind: bool,
    /// The canopy's diameter as it lies on the ground, m.
    pub canopy_diameter_m: f64,
    /// The approach is planned once the canopy is seen this near, m.
    pub plan_within_m: f64,
    /// The stand-off point lies this far upwind of the canopy, m.
    pub standoff_m: f64,
    /// The stand-off point counts as reached within this distance, m.
    pub standoff_radius_m: f64,
    /// The path to the stand-off point keeps this far from the canopy, m.
    pub clearance_m: f64,
    /// The first grab of a sweep is made at this range from the canopy...
    pub sweep_start_m: f64,
    /// ...then every this much nearer...
    pub sweep_step_m: f64,
    /// ...down to this range; the last grab is made where the canopy
    /// counts as reached, as before.
    pub sweep_end_m: f64,
    /// Creeping speed during the sweep (share of top speed).
    pub sweep_speed: f64,
    /// Each further sweep turns its line this much, alternately to each side...
    pub side_step_deg: f64,
    /// ...up to this many steps each way...
    pub max_side_steps: u32,
    /// ...then lines turned beyond the fan by this much more each,
    /// alternately to each side (a canopy lying 50-70 deg off the wind
    /// seen in the descent)...
    pub wide_step_deg: f64,
    /// ...up to this many each way...
    pub max_wide_steps: u32,
    /// ...then the lines halfway between those of the first this-many side
    /// steps each way; then the lines come round again. A grab slips off a
    /// can it reached often enough (field seeds 6, 10, 234: the slip came
    /// on one of the fan's lines, and no try was left for one beside it)
    /// that a line beside one tried is worth a try of its own.
    pub refine_steps: u32,
}

impl Default for ApproachConfig {
    fn default() -> Self {
        Self {
            upwind: true,
            canopy_diameter_m: 1.2,
            plan_within_m: 8.0,
            standoff_m: 6.0,
            standoff_radius_m: 0.5,
            clearance_m: 2.5,
            sweep_start_m: 3.6,
            sweep_step_m: 0.35,
            sweep_end_m: 1.1,
            sweep_speed: 0.08,
            side_step_deg: 8.0,
            max_side_steps: 5,
            wide_step_deg: 15.0,
            max_wide_steps: 2,
            refine_steps: 3,
        }
    }
}

impl ApproachConfig {
    /// The first field out of range, as (field, message).
    pub fn check(&self) -> Result<(), String> {
        let ranges = [
            ("canopy_diameter_m", self.canopy_diameter_m, 0.1, 20.0),
            ("plan_within_m", self.plan_within_m, 1.0, 200.0),
            ("standoff_m", self.standoff_m, 1.0, 100.0),
            ("standoff_radius_m", self.standoff_radius_m, 0.1, 20.0),
            ("clearance_m", self.clearance_m, 0.0, 50.0),
            ("sweep_start_m", self.sweep_start_m, 0.0, 50.0),
            ("sweep_step_m", self.sweep_step_m, 0.05, 10.0),
            ("sweep_end_m", self.sweep_end_m, 0.0, 50.0),
            ("sweep_speed", self.sweep_speed, 0.01, 1.0),
            ("side_step_deg", self.side_step_deg, 0.0, 90.0),
            ("wide_step_deg", self.wide_step_deg, 0.0, 90.0),
        ];
        for (name, v, lo, hi) in ranges {
            if !(lo..=hi).contains(&v) {
                return Err(format!("approach.{name}: {v} is outside {lo}..={hi}"));
            }
        }
        if self.max_side_steps > 18 {
            return Err(format!(
                "approach.max_side_steps: {} is outside 0..=18",
                self.max_side_steps
            ));
        }
        if self.max_wide_steps > 6 {
            return Err(format!(
                "approach.max_wide_steps: {} is outside 0..=6",
                self.max_wide_steps
            ));
        }
        if self.refine_steps > self.max_side_steps {
            return Err(format!(
                "approach.refine_steps: {} is beyond max_side_steps {}",
                self.refine_steps, self.max_side_steps
            ));
        }
        if self.sweep_end_m > self.sweep_start_m {
            return Err(format!(
                "approach.sweep_end_m: {} is beyond sweep_start_m {}",
                self.sweep_end_m, self.sweep_start_m
            ));
        }
        if self.standoff_m <= self.sweep_start_m {
            return Err(format!(
                "approach.standoff_m: {} must be beyond sweep_start_m {}",
                self.standoff_m, self.sweep_start_m
            ));
        }
        Ok(())
    }

    /// The next grab range after one at `range_m`, while the sweep lasts.
    pub fn next_grab(&self, range_m: f64) -> Option<f64> {
        let next = range_m - self.sweep_step_m;
        (next >= self.sweep_end_m - 1e-9).then_some(next)
    }
}

/// The camera's focal length in pixels, from its horizontal field of view.
fn focal_px(t: &TrackedBlob, hfov_deg: f64) -> f64 {
    f64::from(t.width) / 2.0 / (hfov_deg.to_radians() / 2.0).tan()
}

/// Range from the camera to the canopy's centre, from its apparent width;
/// `None` when the blob touches a side or the bottom of the frame (near
/// enough, the bottom cuts the canopy's widest part off).
pub fn range_m(t: &TrackedBlob, hfov_deg: f64, canopy_diameter_m: f64) -> Option<f64> {
    let b = &t.blob;
    if b.left == 0 || b.right + 1 >= t.width || cut_by_bottom(t) || b.right < b.left {
        return None;
    }
    let width_px = f64::from(b.right - b.left + 1);
    Some(focal_px(t, hfov_deg) * canopy_diameter_m / width_px)
}

/// Whether the bottom of the frame cuts the blob: the canopy is too near
/// for its widest part to show.
pub fn cut_by_bottom(t: &TrackedBlob) -> bool {
    t.blob.bottom + 1 >= t.height
}

/// Bearing of the blob off the rover's heading, radians, left positive.
pub fn bearing_rad(t: &TrackedBlob, hfov_deg: f64) -> f64 {
    let dx = t.blob.centroid_x - f64::from(t.width) / 2.0;
    -(dx / focal_px(t, hfov_deg)).atan()
}

/// Where the canopy lies in the odometry frame (`Pose::odometry`), seen
/// from `pose`. The approach is driven in that frame: the fixes wander by
/// a metre or more, which at a 6 m stand-off is 10° off the line.
pub fn canopy_position(
    pose: &Pose,
    t: &TrackedBlob,
    cfg: &ApproachConfig,
    hfov_deg: f64,
) -> Option<Point> {
    let r = range_m(t, hfov_deg, cfg.canopy_diameter_m)?;
    Some(
        pose.odometry
            .offset(pose.heading + bearing_rad(t, hfov_deg), r),
    )
}

/// A point of the odometry frame in the mission frame, as seen from `pose`
/// (for the waypoint behaviour, which steers by the mission frame).
pub fn to_mission(pose: &Pose, odometry_point: Point) -> Point {
    Point::new(
        pose.position.x + odometry_point.x - pose.odometry.x,
        pose.position.y + odometry_point.y - pose.odometry.y,
    )
}

/// The heading of the `n`th sweep's line (toward the canopy), in three
/// passes that come round again when done:
///
/// 1. downwind, then turned by one side step to the left, to the right,
///    two steps to the left, ... up to `max_side_steps`;
/// 2. beyond that fan by one wide step to the left, to the right, ... up
///    to `max_wide_steps`;
/// 3. the lines halfway between those of the first `refine_steps` side
///    steps: half a step to the left, to the right, one and a half, ...
///    (a line beside one that reached the can and slipped off it reaches
///    it again).
pub fn sweep_heading(downwind: f64, n: u32, cfg: &ApproachConfig) -> f64 {
    let fan = 1 + 2 * cfg.max_side_steps;
    let wide = 2 * cfg.max_wide_steps;
    let halves = 2 * cfg.refine_steps.min(cfg.max_side_steps);
    let n = n % (fan + wide + halves);
    // The kth line of a pass that alternates left and right: its side, and
    // how many steps it is turned (1, 1, 2, 2, ...).
    let alternate = |k: u32| {
        let side = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
        (side, f64::from(k / 2 + 1))
    };
    let step = cfg.side_step_deg;
    let (side, turn_deg) = if n == 0 {
        (1.0, 0.0)
    } else if n < fan {
        let (side, k) = alternate(n - 1);
        (side, k * step)
    } else if n < fan + wide {
        let (side, k) = alternate(n - fan);
        let edge = f64::from(cfg.max_side_steps) * step;
        (side, edge + k * cfg.wide_step_deg)
    } else {
        let (side, k) = alternate(n - fan - wide);
        (side, (k - 0.5) * step)
    };
    wrap_angle(downwind + side * turn_deg.to_radians())
}

/// The stand-off point of a sweep along `heading` toward `canopy`.
pub fn standoff_point(canopy: Point, heading: f64, cfg: &ApproachConfig) -> Point {
    canopy.offset(heading + PI, cfg.standoff_m)
}

/// The route from `rover` to `standoff`: straight, or round the canopy's
/// side nearer the rover when the straight line passes too near it (driving
/// over the canopy would drag it, and the can, about).
pub fn route_to_standoff(
    rover: Point,
    canopy: Point,
    standoff: Point,
    cfg: &ApproachConfig,
) -> Vec<Point> {
    if distance_to_segment(canopy, rover, standoff) >= cfg.clearance_m {
        return vec![standoff];
    }
    let along = canopy.heading_to(standoff);
    // The side of the line canopy->standoff the rover is on.
    let cross = (standoff.x - canopy.x) * (rover.y - canopy.y)
        - (standoff.y - canopy.y) * (rover.x - canopy.x);
    let side = if cross >= 0.0 { PI / 2.0 } else { -PI / 2.0 };
    let beside = canopy.offset(along + side, cfg.clearance_m + 1.0);
    vec![beside, standoff]
}

fn distance_to_segment(p: Point, a: Point, b: Point) -> f64 {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let len2 = dx * dx + dy * dy;
    if len2 <= 1e-12 {
        return p.distance(a);
    }
    let t = (((p.x - a.x) * dx + (p.y - a.y) * dy) / len2).clamp(0.0, 1.0);
    p.distance(Point::new(a.x + t * dx, a.y + t * dy))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::Blob;

    fn blob(left: u32, right: u32) -> TrackedBlob {
        TrackedBlob {
            blob: Blob {
                centroid_x: f64::from(left + right) / 2.0,
                centroid_y: 300.0,
                area: 1000,
                left,
                top: 250,
                right,
                bottom: 350,
                color: 0,
            },
            width: 640,
            height: 480,
            fresh: true,
        }
    }

    #[test]
    fn the_range_follows_from_the_canopys_width_and_a_cut_blob_has_none() {
        // 60 degrees across 640 px: f = 554.3 px; 1.2 m at 4 m is 166 px.
        let r = range_m(&blob(237, 402), 60.0, 1.2).unwrap();
        assert!((r - 4.0).abs() < 0.05, "{r}");
        assert_eq!(range_m(&blob(0, 300), 60.0, 1.2), None);
        assert_eq!(range_m(&blob(300, 639), 60.0, 1.2), None);
        // Centred: straight ahead; left of centre: a positive bearing.
        assert!(bearing_rad(&blob(237, 402), 60.0).abs() < 0.01);
        assert!(bearing_rad(&blob(10, 110), 60.0) > 0.4);
    }

    #[test]
    fn sweeps_turn_to_alternate_sides_and_grabs_step_in_to_the_end() {
        let c = ApproachConfig::default();
        let deg = |n| sweep_heading(0.0, n, &c).to_degrees().round();
        let lines: Vec<f64> = (0..23).map(deg).collect();
        assert_eq!(
            lines,
            [
                0.0, 8.0, -8.0, 16.0, -16.0, 24.0, -24.0, 32.0, -32.0, 40.0, -40.0, // the fan
                55.0, -55.0, 70.0, -70.0, // beyond it
                4.0, -4.0, 12.0, -12.0, 20.0, -20.0, // halfway between its inner lines
                0.0, 8.0 // and round again
            ]
        );
        // Without refining or wide lines: the plain fan, round and round.
        let plain = ApproachConfig {
            refine_steps: 0,
            max_wide_steps: 0,
            ..c.clone()
        };
        let plain: Vec<f64> = (0..12)
            .map(|n| sweep_heading(0.0, n, &plain).to_degrees().round())
            .collect();
        assert_eq!(
            plain,
            [0.0, 8.0, -8.0, 16.0, -16.0, 24.0, -24.0, 32.0, -32.0, 40.0, -40.0, 0.0]
        );
        let mut grabs = vec![c.sweep_start_m];
        while let Some(n) = c.next_grab(*grabs.last().unwrap()) {
            grabs.push(n);
        }
        // 3.6, 3.25, ... 1.15: every 0.35 m, the last no nearer than the end.
        assert_eq!(grabs.len(), 8, "{grabs:?}");
        let last = grabs[7];
        assert!(
            last >= c.sweep_end_m && last < c.sweep_end_m + c.sweep_step_m,
            "{grabs:?}"
        );
        assert!(c.check().is_ok());
        let bad = ApproachConfig {
            standoff_m: 2.0,
            ..c
        };
        assert!(bad.check().unwrap_err().contains("standoff_m"));
        let bad = ApproachConfig {
            max_wide_steps: 7,
            ..ApproachConfig::default()
        };
        assert!(bad.check().unwrap_err().contains("max_wide_steps"));
        let bad = ApproachConfig {
            refine_steps: 6,
            ..ApproachConfig::default()
        };
        assert!(bad.check().unwrap_err().contains("refine_steps"));
    }

    #[test]
    fn the_route_goes_round_a_canopy_in_the_way_on_the_rovers_side() {
        let c = ApproachConfig::default();
        let canopy = Point::new(0.0, 0.0);
        // Sweeping east: the stand-off point is 6 m west of the canopy.
        let standoff = standoff_point(canopy, 0.0, &c);
        assert!((standoff.x + 6.0).abs() < 1e-9 && standoff.y.abs() < 1e-9);
        // From the west: straight there.
        assert_eq!(
            route_to_standoff(Point::new(-20.0, 0.0), canopy, standoff, &c),
            vec![standoff]
        );
        // From the east, a little north: round the north side first.
        let route = route_to_standoff(Point::new(10.0, 1.0), canopy, standoff, &c);
        assert_eq!(route.len(), 2);
        assert!(route[0].y >= c.clearance_m, "{route:?}");
    }
}
