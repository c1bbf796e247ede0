//! waypoint_attract: a trajectory toward the current waypoint of a route
//! (thesis 3.2.2.1).
//!
//! Direction is the heading to the waypoint relative to the rover's heading;
//! magnitude is the thesis's discrete 0 (no trajectory, or arrived) or 1.
//! Fusion normalises magnitudes away (a lone behaviour always fuses to 1),
//! so the approach speed is a separate data output, `speed_limit`: it falls
//! over the last metres before the route's final goal so that a rover doing
//! 4.5 m/s stops where it means to (overrunning the target was a 2007 field
//! failure). Intermediate waypoints are passed at speed.

use super::pose_estimator::Pose;
use crate::geo::{wrap_angle, Point, Vector2};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct WaypointAttractConfig {
    /// An intermediate waypoint counts as passed within this distance.
    pub waypoint_reached_m: f64,
    /// Distance from the final goal at which the magnitude starts to fall.
    pub slowdown_m: f64,
    /// The least magnitude while still approaching the goal.
    pub min_magnitude: f64,
    /// Within this distance of the final goal the behaviour outputs zero.
    pub arrived_m: f64,
}

impl Default for WaypointAttractConfig {
    fn default() -> Self {
        Self {
            waypoint_reached_m: 10.0,
            slowdown_m: 25.0,
            min_magnitude: 0.08,
            arrived_m: 1.5,
        }
    }
}

/// Tracking state, as reported to telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum AttractState {
    /// No route, or no pose to steer from.
    None,
    Tracking,
    Arrived,
}

impl AttractState {
    pub fn name(self) -> &'static str {
        match self {
            AttractState::None => "NONE",
            AttractState::Tracking => "TRACKING",
            AttractState::Arrived => "ARRIVED",
        }
    }
}

#[derive(Debug, Clone)]
pub struct WaypointAttract {
    cfg: WaypointAttractConfig,
    route: Vec<Point>,
    index: usize,
    state: AttractState,
    dist_to_waypoint: Option<f64>,
    dist_to_goal: Option<f64>,
    speed_limit: f64,
}

impl WaypointAttract {
    pub fn new(cfg: WaypointAttractConfig) -> Self {
        Self {
            cfg,
            route: Vec::new(),
            index: 0,
            state: AttractState::None,
            dist_to_waypoint: None,
            dist_to_goal: None,
            speed_limit: 1.0,
        }
    }

    /// The largest magnitude the fused trajectory should have while this
    /// behaviour approaches its final goal (1 when far away).
    pub fn speed_limit(&self) -> f64 {
        self.speed_limit
    }

    /// Replaces the route. The last point is the final goal.
    pub fn set_route(&mut self, route: Vec<Point>) {
        if route != self.route {
            tracing::debug!(target: "waypoint_attract", waypoints = route.len(), goal_x = route.last().map(|p| p.x), goal_y = route.last().map(|p| p.y), "new route");
            self.route = route;
            self.index = 0;
        }
    }

    pub fn clear_route(&mut self) {
        self.route.clear();
        self.index = 0;
    }

    pub fn route(&self) -> &[Point] {
        &self.route
    }

    /// The waypoint currently steered for.
    pub fn current_waypoint(&self) -> Option<Point> {
        self.route.get(self.index).copied()
    }

    pub fn state(&self) -> AttractState {
        self.state
    }

    /// Distance to the current waypoint (the thesis's `dist_to_waypoint`).
    pub fn dist_to_waypoint(&self) -> Option<f64> {
        self.dist_to_waypoint
    }

    /// Straight-line distance to the route's final goal.
    pub fn dist_to_goal(&self) -> Option<f64> {
        self.dist_to_goal
    }

    pub fn update(&mut self, pose: Option<Pose>) -> Vector2 {
        let (Some(pose), Some(&goal)) = (pose, self.route.last()) else {
            self.state = AttractState::None;
            self.speed_limit = 1.0;
            self.dist_to_waypoint = None;
            self.dist_to_goal = pose
                .zip(self.route.last())
                .map(|(p, g)| p.position.distance(*g));
            return Vector2::ZERO;
        };
        // Skip every intermediate waypoint already within reach.
        while self.index + 1 < self.route.len()
            && pose.position.distance(self.route[self.index]) <= self.cfg.waypoint_reached_m
        {
            self.index += 1;
            tracing::debug!(target: "waypoint_attract", index = self.index, "waypoint passed");
        }
        let target = self.route[self.index];
        let dist_wp = pose.position.distance(target);
        let dist_goal = pose.position.distance(goal);
        self.dist_to_waypoint = Some(dist_wp);
        self.dist_to_goal = Some(dist_goal);
        if dist_goal <= self.cfg.arrived_m {
            self.state = AttractState::Arrived;
            return Vector2::ZERO;
        }
        self.state = AttractState::Tracking;
        let direction = wrap_angle(pose.position.heading_to(target) - pose.heading);
        self.speed_limit = if self.index + 1 == self.route.len() && dist_goal < self.cfg.slowdown_m
        {
            (dist_goal / self.cfg.slowdown_m).max(self.cfg.min_magnitude)
        } else {
            1.0
        };
        Vector2::new(1.0, direction)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn pose(x: f64, y: f64, heading: f64) -> Option<Pose> {
        Some(Pose {
            position: Point::new(x, y),
            heading,
            speed_mps: 0.0,
            odometry: Point::new(0.0, 0.0),
        })
    }

    #[test]
    fn no_route_or_no_pose_gives_zero() {
        let mut wa = WaypointAttract::new(WaypointAttractConfig::default());
        assert_eq!(wa.update(pose(0.0, 0.0, 0.0)), Vector2::ZERO);
        assert_eq!(wa.state(), AttractState::None);
        wa.set_route(vec![Point::new(100.0, 0.0)]);
        assert_eq!(wa.update(None), Vector2::ZERO);
        assert_eq!(wa.state(), AttractState::None);
    }

    #[test]
    fn direction_is_relative_to_heading_left_positive() {
        let mut wa = WaypointAttract::new(WaypointAttractConfig::default());
        wa.set_route(vec![Point::new(0.0, 100.0)]);
        // Facing east, a waypoint to the north is 90 degrees to the left.
        let v = wa.update(pose(0.0, 0.0, 0.0));
        assert!((v.direction - FRAC_PI_2).abs() < 1e-9);
        assert_eq!(v.magnitude, 1.0);
        // Facing north-west, it is 45 degrees to the right.
        let v = wa.update(pose(0.0, 0.0, 1.5 * FRAC_PI_2));
        assert!(
            (v.direction + FRAC_PI_2 / 2.0).abs() < 1e-9,
            "{}",
            v.direction
        );
        assert!((wa.dist_to_goal().expect("dist") - 100.0).abs() < 1e-9);
    }

    #[test]
    fn passes_intermediate_waypoints_and_slows_for_the_goal() {
        let mut wa = WaypointAttract::new(WaypointAttractConfig::default());
        wa.set_route(vec![Point::new(50.0, 0.0), Point::new(50.0, 50.0)]);
        wa.update(pose(40.0, 0.0, 0.0));
        assert_eq!(wa.current_waypoint(), Some(Point::new(50.0, 50.0)));
        let v = wa.update(pose(50.0, 40.0, FRAC_PI_2));
        assert_eq!(v.magnitude, 1.0, "the trajectory itself stays discrete");
        assert!(
            wa.speed_limit() < 1.0 && wa.speed_limit() > 0.0,
            "{}",
            wa.speed_limit()
        );
        let v = wa.update(pose(50.0, 49.0, FRAC_PI_2));
        assert_eq!(v, Vector2::ZERO);
        assert_eq!(wa.state(), AttractState::Arrived);
    }

    #[test]
    fn magnitude_never_drops_below_the_floor_while_approaching() {
        let cfg = WaypointAttractConfig::default();
        let mut wa = WaypointAttract::new(cfg.clone());
        wa.set_route(vec![Point::new(2.0, 0.0)]);
        wa.update(pose(0.0, 0.0, 0.0));
        assert_eq!(wa.speed_limit(), cfg.min_magnitude);
    }
}
