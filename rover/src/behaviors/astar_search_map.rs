//! astar_search_map: the deliberative agent (thesis 3.2.2.3). Given the
//! rover's position and a goal, plans a route around the map's no-go cells.
//!
//! It plans at a low rate (every `replan_interval_s`, about 20 s) or when its
//! goal changes, and otherwise keeps relaying the last route. It reports an
//! error state when the search budget is spent, there is no path, or start
//! or goal are off the map; the controller then sends the goal straight to
//! waypoint_attract (thesis 3.2.3). A start or goal inside a blocked cell is
//! planned from/to the nearest free cell, and logged.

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
    /// Search budget in expanded nodes (deterministic, unlike wall time).
    pub budget_nodes: usize,
    /// Smoothed legs keep this far from blocked cells, metres.
    pub clearance_m: f64,
}

impl Default for AStarSearchMapConfig {
    fn default() -> Self {
        Self {
            replan_interval_s: 20.0,
            goal_change_m: 25.0,
            budget_nodes: 250_000,
            clearance_m: route::DEFAULT_CLEARANCE_M,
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
        let due = self
            .planned_at
            .is_none_or(|t| now - t >= self.cfg.replan_interval_s);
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
        match route::plan_with(
            &mut self.workspace,
            &map,
            pose.position,
            goal,
            self.cfg.budget_nodes,
            self.cfg.clearance_m,
        ) {
            Ok(route) => {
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

    fn set_status(&mut self, status: PlanStatus, why: &str) {
        if status != self.status {
            tracing::warn!(target: "astar_search_map", status = status.name(), reason = why, "planner error");
        }
        self.status = status;
        self.route.clear();
        self.cost_m = None;
    }
}
