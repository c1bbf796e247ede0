//! Abstract behaviours 1 and 3, the long game: plan to the goal around the
//! no-go zones, attract along the route, fuse with the sonar's wander.

use super::*;

impl Controller {
    /// Behaviours 1 and 3: plan to the goal, attract to the route, hold still
    /// without a goal or while waiting at the CanSat.
    pub(super) fn long_game(
        &mut self,
        behavior: AbstractBehavior,
        goal: Option<Point>,
        sensors: &Sensors,
        now: f64,
        outputs: &mut PrimitiveOutputs,
    ) -> Vector2 {
        self.goal = goal;
        let wander = if self.tasks.sonar_avoidance {
            self.sonar_wander.update(sensors)
        } else {
            Vector2::ZERO
        };
        let Some(goal) = goal else {
            // Behaviour 1 before the beacon is GOOD: hold still.
            self.waypoint_attract.clear_route();
            self.set_route_source(RouteSource::None);
            return Vector2::ZERO;
        };
        if self.tasks.planner {
            tick_budget::time(Stage::Planner, || {
                self.astar.update(self.pose, Some(goal), now)
            });
            if self.astar.failing() {
                self.waypoint_attract.clear_route();
                self.hold_for_a_path(behavior, now);
                return Vector2::ZERO;
            }
            if self.no_path_since.take().is_some() {
                tracing::info!(target: "controller", event = crate::event::Event::PathFound.name(), "the planner found a path again");
            }
        }
        match self.astar.route().filter(|_| self.tasks.planner) {
            Some(route) => {
                let route = route.to_vec();
                self.set_route_source(RouteSource::Planner);
                self.waypoint_attract.set_route(route);
            }
            None => {
                self.set_route_source(RouteSource::Direct);
                self.waypoint_attract.set_route(vec![goal]);
            }
        }
        let attract = self.waypoint_attract.update(self.pose);
        let waiting = behavior == AbstractBehavior::LongGameOut && self.dwell_since.is_some();
        if waiting {
            return Vector2::ZERO;
        }
        outputs.attract = attract;
        outputs.wander = wander;
        let fused = abstract_fuse(
            &[("waypoint_attract", attract), ("sonar_wander", wander)],
            self.weights_for(behavior),
        );
        // The approach speed limit is data, applied after fusion.
        Vector2::new(
            fused.magnitude.min(self.waypoint_attract.speed_limit()),
            fused.direction,
        )
    }

    pub(super) fn weights_for(&self, behavior: AbstractBehavior) -> &BTreeMap<String, f64> {
        match behavior {
            AbstractBehavior::LongGameOut => &self.weights.behavior_1,
            AbstractBehavior::ShortGame => &self.weights.behavior_2,
            AbstractBehavior::LongGameHome => &self.weights.behavior_3,
        }
    }

    pub(super) fn set_route_source(&mut self, source: RouteSource) {
        if source == self.route_source {
            return;
        }
        match source {
            RouteSource::Direct if self.tasks.planner => tracing::warn!(
                target: "controller",
                planner = self.astar.status().name(),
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
