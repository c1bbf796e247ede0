//! astar_search_map: the deliberative agent (thesis 3.2.2.3). Given the
//! rover's position and a goal, plans a route around the map's no-go cells.
//!
//! It plans at a low rate (every `replan_interval_s`, about 20 s) or when its
//! goal changes, and otherwise keeps relaying the last route. It reports an
//! error state when the search budget is spent or there is no path; it then
//! tries again every `retry_interval_s` with `retry_budget_factor` times the
//! budget, while the controller holds the rover still (and, after a bounded
//! time, treats the goal as unreachable). Never a straight line through a
//! known zone. A start or goal off the map is planned from/to the map's
//! point nearest it, the rest driven straight (no zones are known outside
//! the map). A start or goal inside a blocked cell is planned from/to the
//! nearest free cell, and logged.

use super::pose_estimator::Pose;
use crate::geo::Point;
use crate::planner::{route, Map, RouteError, SearchWorkspace};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AStarSearchMapConfig {
    /// Plan again this often even when nothing changed.
    pub replan_interval_s: f64,
    /// A goal that moved farther than this since the last plan is new.
    pub goal_change_m: f64,
    /// Search budget in work units: jump points expanded plus 64-cell words
    /// scanned (`planner::jps`; deterministic, unlike wall time).
    pub budget_nodes: usize,
    /// Smoothed legs keep this far from blocked cells, metres.
    pub clearance_m: f64,
    /// After no path or a spent budget, plan again this soon...
    pub retry_interval_s: f64,
    /// ...with this many times the budget.
    pub retry_budget_factor: usize,
}

impl Default for AStarSearchMapConfig {
    fn default() -> Self {
        Self {
            replan_interval_s: 20.0,
            goal_change_m: 25.0,
            budget_nodes: 250_000,
            clearance_m: route::DEFAULT_CLEARANCE_M,
            retry_interval_s: 2.0,
            retry_budget_factor: 4,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// Not asked to plan yet.
    Idle,
    Ok,
    NoMap,
    NoPose,
    NoPath,
    BudgetExhausted,
    StartOffMap,
    GoalOffMap,
}

impl PlanStatus {
    pub fn name(self) -> &'static str {
        match self {
            PlanStatus::Idle => "idle",
            PlanStatus::Ok => "ok",
            PlanStatus::NoMap => "no_map",
            PlanStatus::NoPose => "no_pose",
            PlanStatus::NoPath => "no_path",
            PlanStatus::BudgetExhausted => "budget_exhausted",
            PlanStatus::StartOffMap => "start_off_map",
            PlanStatus::GoalOffMap => "goal_off_map",
        }
    }
}

#[derive(Debug)]
pub struct AStarSearchMap {
    cfg: AStarSearchMapConfig,
    workspace: SearchWorkspace,
    map: Option<Arc<Map>>,
    status: PlanStatus,
    route: Vec<Point>,
    cost_m: Option<f64>,
    planned_at: Option<f64>,
    planned_goal: Option<Point>,
    plans: u64,
}

impl AStarSearchMap {
    pub fn new(cfg: AStarSearchMapConfig, map: Option<Arc<Map>>) -> Self {
        Self {
            cfg,
            workspace: SearchWorkspace::new(),
            map,
            status: PlanStatus::Idle,
            route: Vec::new(),
            cost_m: None,
            planned_at: None,
            planned_goal: None,
            plans: 0,
        }
    }

    /// Swaps the map; the next update plans on it.
    pub fn set_map(&mut self, map: Option<Arc<Map>>) {
        self.map = map;
        self.planned_at = None;
    }

    pub fn map(&self) -> Option<&Arc<Map>> {
        self.map.as_ref()
    }

    pub fn status(&self) -> PlanStatus {
        self.status
    }

    /// The route (excluding the start), when the last plan succeeded.
    pub fn route(&self) -> Option<&[Point]> {
        (self.status == PlanStatus::Ok).then_some(self.route.as_slice())
    }

    pub fn cost_m(&self) -> Option<f64> {
        self.cost_m.filter(|_| self.status == PlanStatus::Ok)
    }

    /// Mission time of the last plan.
    pub fn planned_at(&self) -> Option<f64> {
        self.planned_at
    }

    pub fn plans(&self) -> u64 {
        self.plans
    }

    /// Forgets the goal, so that the next goal given plans at once.
    pub fn reset(&mut self) {
        self.planned_goal = None;
        self.planned_at = None;
        self.status = PlanStatus::Idle;
        self.route.clear();
    }

    /// Plans when due. Returns true when it planned this tick.
    pub fn update(&mut self, pose: Option<Pose>, goal: Option<Point>, now: f64) -> bool {
        let Some(goal) = goal else {
            return false;
        };
        let goal_changed = self
            .planned_goal
            .is_none_or(|g| g.distance(goal) > self.cfg.goal_change_m);
        let failing = matches!(
            self.status,
            PlanStatus::NoPath | PlanStatus::BudgetExhausted
        );
        let interval = if failing {
            self.cfg.retry_interval_s
        } else {
            self.cfg.replan_interval_s
        };
        let due = self.planned_at.is_none_or(|t| now - t >= interval);
        if !goal_changed && !due {
            return false;
        }
        self.planned_at = Some(now);
        self.planned_goal = Some(goal);
        self.plans += 1;
        let Some(map) = self.map.clone() else {
            self.set_status(PlanStatus::NoMap, "no map loaded");
            return true;
        };
        let Some(pose) = pose else {
            self.set_status(PlanStatus::NoPose, "no position to plan from");
            return true;
        };
        let budget = if failing {
            self.cfg
                .budget_nodes
                .saturating_mul(self.cfg.retry_budget_factor.max(1))
        } else {
            self.cfg.budget_nodes
        };
        let start_in = nearest_on_map(&map, pose.position);
        let goal_in = nearest_on_map(&map, goal);
        if (start_in != pose.position || goal_in != goal)
            && !map.segment_crosses_blocked(pose.position, goal)
        {
            // Off the map at one end, and the straight line crosses no
            // known zone: straight there.
            tracing::info!(target: "astar_search_map", start_off_map = start_in != pose.position, goal_off_map = goal_in != goal, "off the map, the straight line to the goal crosses no zone: going straight");
            self.status = PlanStatus::Ok;
            self.cost_m = Some(pose.position.distance(goal));
            self.route = vec![goal];
            return true;
        }
        if start_in != pose.position {
            tracing::info!(target: "astar_search_map", x = start_in.x, y = start_in.y, "start is off the map: driving straight to the map's nearest point, planning from there");
        }
        if goal_in != goal {
            tracing::info!(target: "astar_search_map", x = goal_in.x, y = goal_in.y, "goal is off the map: planning to the map's point nearest it, then straight on");
        }
        match route::plan_with(
            &mut self.workspace,
            &map,
            start_in,
            goal_in,
            budget,
            self.cfg.clearance_m,
        ) {
            Ok(mut route) => {
                if start_in != pose.position {
                    route.waypoints.insert(0, start_in);
                }
                if goal_in != goal {
                    route.waypoints.push(goal);
                }
                if let Some(cell) = route.start_moved {
                    tracing::info!(target: "astar_search_map", x = cell.x, y = cell.y, "start is in a blocked cell: planning from the nearest free cell");
                }
                if let Some(cell) = route.goal_moved {
                    tracing::info!(target: "astar_search_map", x = cell.x, y = cell.y, "goal is in a blocked cell: planning to the nearest free cell");
                }
                tracing::info!(
                    target: "astar_search_map",
                    waypoints = route.waypoints.len(),
                    cost_m = route.cost_m,
                    grid_cost_m = route.grid_cost_m,
                    expanded = route.expanded,
                    goal_changed,
                    "planned"
                );
                self.status = PlanStatus::Ok;
                self.cost_m = Some(route.cost_m);
                self.route = route.waypoints;
            }
            Err(e) => {
                let status = match &e {
                    RouteError::StartOffMap(_) => PlanStatus::StartOffMap,
                    RouteError::GoalOffMap(_) => PlanStatus::GoalOffMap,
                    RouteError::NoPath { .. } | RouteError::NoFreeCell => PlanStatus::NoPath,
                    RouteError::BudgetExhausted { .. } => PlanStatus::BudgetExhausted,
                };
                self.set_status(status, &e.to_string());
            }
        }
        true
    }

    /// Whether the last plan failed for want of a path or of budget.
    pub fn failing(&self) -> bool {
        matches!(
            self.status,
            PlanStatus::NoPath | PlanStatus::BudgetExhausted
        )
    }

    fn set_status(&mut self, status: PlanStatus, why: &str) {
        if status != self.status {
            tracing::warn!(target: "astar_search_map", status = status.name(), reason = why, "planner error");
        }
        self.status = status;
        self.route.clear();
        self.cost_m = None;
    }
}

/// `p` itself on the map, else the map's point nearest it (half a cell
/// inside the edge).
fn nearest_on_map(map: &Map, p: Point) -> Point {
    if map.cell_of(p).is_some() {
        return p;
    }
    let (x, y) = map.to_cell_coords(p);
    let w = f64::from(map.grid.width());
    let h = f64::from(map.grid.height());
    let clamp = |v: f64, max: f64| {
        if v.is_finite() {
            v.clamp(0.5, (max - 0.5).max(0.5))
        } else {
            max / 2.0
        }
    };
    map.from_cell_coords((clamp(x, w), clamp(y, h)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::{Bounds, Cell};

    /// A 2 km square map with a wall across the middle; `gap` leaves its top open.
    fn walled_map(gap: bool) -> Arc<Map> {
        let bounds = Bounds {
            south: 39.78,
            west: -119.99,
            north: 39.80,
            east: -119.965,
        };
        let mut map = Map::build("test", vec![], bounds, 70.0).expect("map");
        let x = map.grid.width() / 2;
        let top = if gap {
            map.grid.height() - 3
        } else {
            map.grid.height()
        };
        for y in 0..top {
            map.grid.set_blocked(Cell::new(x, y), true);
        }
        Arc::new(map)
    }

    fn pose_at(map: &Map, cx: f64, cy: f64) -> Option<Pose> {
        Some(Pose {
            position: map.from_cell_coords((cx, cy)),
            heading: 0.0,
            speed_mps: 0.0,
            odometry: Point::new(0.0, 0.0),
        })
    }

    fn cfg() -> AStarSearchMapConfig {
        AStarSearchMapConfig {
            replan_interval_s: 20.0,
            goal_change_m: 25.0,
            budget_nodes: 100_000,
            clearance_m: 20.0,
            retry_interval_s: 2.0,
            retry_budget_factor: 4,
        }
    }

    #[test]
    fn off_the_map_it_plans_to_the_edge_and_goes_straight_on() {
        let map = walled_map(true);
        let mut a = AStarSearchMap::new(cfg(), Some(map.clone()));
        // The goal 500 m west of the map, the start on it beyond the wall.
        let off = Point::new(map.origin.x - 500.0, map.from_cell_coords((0.0, 3.5)).y);
        let start = f64::from(map.grid.width() / 2) + 5.5;
        a.update(pose_at(&map, start, 3.5), Some(off), 0.0);
        assert_eq!(a.status(), PlanStatus::Ok);
        let route = a.route().expect("route").to_vec();
        assert_eq!(*route.last().expect("goal"), off);
        let edge = route[route.len() - 2];
        assert!(
            map.cell_of(edge).is_some(),
            "the last planned point is on the map"
        );
        let mut prev = map.from_cell_coords((start, 3.5));
        for &w in &route {
            assert!(
                !map.segment_crosses_blocked(prev, w),
                "no leg crosses the wall"
            );
            prev = w;
        }
        // Start off the map, the wall between: straight to the map's
        // nearest point first, planned from there.
        let goal = map.from_cell_coords((start, 3.5));
        let mut b = AStarSearchMap::new(cfg(), Some(map.clone()));
        b.update(
            Some(Pose {
                position: off,
                heading: 0.0,
                speed_mps: 0.0,
                odometry: Point::new(0.0, 0.0),
            }),
            Some(goal),
            0.0,
        );
        assert_eq!(b.status(), PlanStatus::Ok);
        let first = b.route().expect("route")[0];
        assert!(map.cell_of(first).is_some());
        assert!(first.x - map.origin.x < map.cell_m, "{first:?}");
        // No zone on the straight line: straight there.
        let near = map.from_cell_coords((2.5, 3.5));
        let mut c = AStarSearchMap::new(cfg(), Some(map.clone()));
        c.update(
            Some(Pose {
                position: off,
                heading: 0.0,
                speed_mps: 0.0,
                odometry: Point::new(0.0, 0.0),
            }),
            Some(near),
            0.0,
        );
        assert_eq!(c.route().expect("route"), &[near]);
    }

    #[test]
    fn plans_at_a_low_rate_or_when_the_goal_moves() {
        let map = walled_map(true);
        let mut a = AStarSearchMap::new(cfg(), Some(map.clone()));
        assert_eq!(a.status(), PlanStatus::Idle);
        let goal = map.from_cell_coords((25.5, 3.5));
        assert!(a.update(pose_at(&map, 2.5, 2.5), Some(goal), 0.0));
        assert_eq!(a.status(), PlanStatus::Ok);
        assert_eq!(*a.route().expect("route").last().expect("goal"), goal);
        // Not again until 20 s have passed...
        assert!(!a.update(pose_at(&map, 3.0, 2.5), Some(goal), 10.0));
        // ...unless the goal moved more than 25 m.
        let moved = Point::new(goal.x + 30.0, goal.y);
        assert!(a.update(pose_at(&map, 3.0, 2.5), Some(moved), 11.0));
        assert!(!a.update(
            pose_at(&map, 3.0, 2.5),
            Some(Point::new(moved.x + 10.0, moved.y)),
            12.0
        ));
        assert!(a.update(pose_at(&map, 3.0, 2.5), Some(moved), 31.0));
        assert_eq!(a.plans(), 3);
        // Every leg of the route stays out of the wall.
        let mut prev = map.from_cell_coords((3.0, 2.5));
        for &w in a.route().expect("route") {
            assert!(!map.segment_crosses_blocked(prev, w));
            prev = w;
        }
    }

    #[test]
    fn reports_errors_instead_of_a_route() {
        let map = walled_map(false);
        let mut a = AStarSearchMap::new(cfg(), Some(map.clone()));
        let goal = map.from_cell_coords((25.5, 3.5));
        a.update(pose_at(&map, 2.5, 2.5), Some(goal), 0.0);
        assert_eq!(a.status(), PlanStatus::NoPath);
        assert!(a.route().is_none() && a.cost_m().is_none());

        // Failing, it tries again soon with a larger budget.
        assert!(a.update(pose_at(&map, 2.5, 2.5), Some(goal), 2.0));
        assert_eq!(a.status(), PlanStatus::NoPath);
        a.update(None, Some(goal), 300.0);
        assert_eq!(a.status(), PlanStatus::NoPose);

        let open = walled_map(true);
        let mut tight = AStarSearchMap::new(
            AStarSearchMapConfig {
                budget_nodes: 5,
                ..cfg()
            },
            Some(open.clone()),
        );
        tight.update(pose_at(&open, 2.5, 2.5), Some(goal), 0.0);
        assert_eq!(tight.status(), PlanStatus::BudgetExhausted);

        let mut none = AStarSearchMap::new(cfg(), None);
        none.update(pose_at(&map, 2.5, 2.5), Some(goal), 0.0);
        assert_eq!(none.status(), PlanStatus::NoMap);
        // No goal: nothing to do, nothing planned.
        assert!(!none.update(pose_at(&map, 2.5, 2.5), None, 50.0));
    }

    #[test]
    fn a_goal_inside_a_blocked_cell_is_planned_to_the_nearest_free_cell() {
        let map = walled_map(true);
        let mut a = AStarSearchMap::new(cfg(), Some(map.clone()));
        let x = f64::from(map.grid.width() / 2);
        let inside = map.from_cell_coords((x + 0.5, 5.5));
        a.update(pose_at(&map, 2.5, 5.5), Some(inside), 0.0);
        assert_eq!(a.status(), PlanStatus::Ok);
        let end = *a.route().expect("route").last().expect("end");
        let end_cell = map.cell_of(end).expect("on map");
        assert!(!map.grid.is_blocked(end_cell));
        assert!(
            end.distance(inside) <= 1.5 * map.cell_m,
            "{}",
            end.distance(inside)
        );
    }
}
