//! What abstract behaviours 1 and 3 share, the long game: plan to the goal
//! around the no-go zones, attract along the route, fuse with the sonar's
//! wander. `LongGameOut` and `LongGameHome` each own one. A tick has two
//! steps, around the controller's update of the observing behaviours:
//! `aim` (plan, set the route) before it, `update` (fuse) after it.

use super::abstract_behaviors::AbstractBehavior;
use super::config::Weights;
use super::fusion;
use super::tick_context::TickContext;
use crate::geo::{Point, Vector2};
use crate::tick_budget::{self, Stage};
use std::collections::BTreeMap;

/// Where the current route comes from (logged when it changes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum RouteSource {
    None,
    Planner,
    Direct,
}

/// How far the long game got toward a route this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Aim {
    /// No goal (behaviour 1 before the beacon is GOOD, holding): hold still.
    NoGoal,
    /// The planner found no path: hold while it re-plans.
    NoPath,
    /// `waypoint_attract` follows a route to the goal.
    Route,
}

/// What the goal handed to `LongGame::aim` is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum GoalKind {
    /// The CanSat's estimate or the flag: no path to it, held long enough,
    /// gives it up.
    Destination,
    /// The point under the falling CanSat (behaviour 1 before the beacon
    /// is GOOD): no path to it only holds the rover still.
    UnderDescent,
}

/// The long game of one abstract behaviour (1 or 3).
#[derive(Debug)]
pub(super) struct LongGame {
    behavior: AbstractBehavior,
    route_source: RouteSource,
    aim: Aim,
}

impl LongGame {
    pub fn new(behavior: AbstractBehavior) -> Self {
        Self {
            behavior,
            route_source: RouteSource::None,
            aim: Aim::NoGoal,
        }
    }

    pub fn route_source(&self) -> RouteSource {
        self.route_source
    }

    /// Before the observing behaviours update: plan to the goal (a new A*
    /// search costs, so only the active long game asks for one) and give
    /// `waypoint_attract` the route it follows this tick.
    pub fn aim(&mut self, goal: Option<Point>, kind: GoalKind, ctx: &mut TickContext) {
        let Some(goal) = goal else {
            // Behaviour 1 before the beacon is GOOD, not following the
            // descent or near enough the point under it: hold still.
            ctx.waypoint_attract.clear_route();
            self.set_route_source(RouteSource::None, ctx);
            self.aim = Aim::NoGoal;
            return;
        };
        if ctx.tasks.planner {
            let (pose, now) = (ctx.pose, ctx.now);
            let astar = &mut *ctx.astar;
            tick_budget::time(Stage::Planner, || astar.update(pose, Some(goal), now));
            if ctx.astar.failing() {
                ctx.waypoint_attract.clear_route();
                ctx.requests.no_path = kind == GoalKind::Destination;
                self.aim = Aim::NoPath;
                return;
            }
            if ctx.no_path_since.take().is_some() {
                tracing::info!(target: "controller", event = crate::event::Event::PathFound.name(), "the planner found a path again");
            }
        }
        match ctx.astar.route().filter(|_| ctx.tasks.planner) {
            Some(route) => {
                let route = route.to_vec();
                self.set_route_source(RouteSource::Planner, ctx);
                ctx.waypoint_attract.set_route(route);
            }
            None => {
                self.set_route_source(RouteSource::Direct, ctx);
                ctx.waypoint_attract.set_route(vec![goal]);
            }
        }
        self.aim = Aim::Route;
    }

    /// After the observing behaviours updated: fuse the attract along the
    /// route with the sonar's wander; hold still without a route or while
    /// waiting at the CanSat.
    pub fn update(&mut self, ctx: &mut TickContext) -> Vector2 {
        let waiting = self.behavior == AbstractBehavior::LongGameOut && ctx.dwelling;
        if self.aim != Aim::Route || waiting {
            return Vector2::ZERO;
        }
        let attract = ctx.outputs.attract;
        // sonar_wander observes on every tick; it steers only a rover whose
        // tasks include sonar avoidance.
        let wander = if ctx.tasks.sonar_avoidance {
            ctx.outputs.wander
        } else {
            Vector2::ZERO
        };
        ctx.outputs.fused.attract = true;
        ctx.outputs.fused.wander = ctx.tasks.sonar_avoidance;
        let fused = abstract_fuse(
            &[("waypoint_attract", attract), ("sonar_wander", wander)],
            weights_for(ctx.weights, self.behavior),
        );
        // The approach speed limit is data, applied after fusion.
        Vector2::new(
            fused.magnitude.min(ctx.waypoint_attract.speed_limit()),
            fused.direction,
        )
    }

    fn set_route_source(&mut self, source: RouteSource, ctx: &TickContext) {
        if source == self.route_source {
            return;
        }
        match source {
            RouteSource::Direct if ctx.tasks.planner => tracing::warn!(
                target: "controller",
                planner = ctx.astar.status().name(),
                "planner has no path: goal goes straight to waypoint_attract"
            ),
            RouteSource::Direct => {
                tracing::info!(target: "controller", "no planner: goal goes straight to waypoint_attract")
            }
            RouteSource::Planner => {
                tracing::info!(target: "controller", "following the planner's route")
            }
            RouteSource::None => tracing::info!(target: "controller", "no goal: holding still"),
        }
        self.route_source = source;
    }
}

/// An abstract behaviour's weights (`[weights.behavior_N]`).
pub(super) fn weights_for(weights: &Weights, behavior: AbstractBehavior) -> &BTreeMap<String, f64> {
    match behavior {
        AbstractBehavior::LongGameOut => &weights.behavior_1,
        AbstractBehavior::ShortGame => &weights.behavior_2,
        AbstractBehavior::LongGameHome => &weights.behavior_3,
    }
}

/// Fuses named trajectories with an abstract behaviour's weights.
pub(super) fn abstract_fuse(
    outputs: &[(&str, Vector2)],
    weights: &BTreeMap<String, f64>,
) -> Vector2 {
    tick_budget::time(Stage::Fusion, || {
        let weighted: Vec<(Vector2, f64)> = outputs
            .iter()
            .map(|(name, v)| (*v, Weights::weight(weights, name)))
            .collect();
        fusion::fuse(&weighted)
    })
}
