//! Abstract behaviour 1, the long game out (thesis 3.2.2.2): drive to the
//! beacon's estimate of the CanSat, holding still while the rover waits at
//! the estimate.
//!
//! Before the tracker's data is GOOD the thesis held still at the start: a
//! goal 1000 ft up is not a goal. But a parachute drifts downwind, and in
//! the strong wind of thesis 4.3 it lands kilometres away, 10 minutes of
//! the hour later: waiting spent the time the drive home needed (issue 12:
//! the field campaign's `time_budget` failures). So, with
//! `follow_descent`, the rover drives toward where `landing_forecast`
//! says the CanSat will land, and holds once within a distance of it that
//! grows with the time still to fall (the forecast assumes the wind below
//! the CanSat is the wind at it). The CanSat is not a goal yet: no short
//! game starts, and a forecast the planner finds no path to is only a
//! reason to hold, never to give the CanSat up.

use super::abstract_behaviors::AbstractBehavior;
use super::long_game::{GoalKind, LongGame, RouteSource};
use super::tick_context::TickContext;
use super::BehaviorOutput;
use crate::geo::Point;

/// Holding near the forecast, the rover sets off again beyond this many
/// times the hold distance.
const RESUME_FACTOR: f64 = 1.3;

#[derive(Debug)]
pub(super) struct LongGameOut {
    game: LongGame,
    /// Whether the rover is following the descent (logged when it changes).
    following: bool,
}

impl LongGameOut {
    pub fn new() -> Self {
        Self {
            game: LongGame::new(AbstractBehavior::LongGameOut),
            following: false,
        }
    }

    pub fn route_source(&self) -> RouteSource {
        self.game.route_source()
    }

    /// Whether the rover drives toward the landing forecast (the beacon
    /// not yet GOOD).
    pub fn following_descent(&self) -> bool {
        self.following
    }

    pub fn enter(&mut self, ctx: &mut TickContext) {
        ctx.reset_route();
    }

    /// Plans toward the goal and sets the route (see `LongGame::aim`).
    pub fn aim(&mut self, ctx: &mut TickContext) {
        if let Some(goal) = ctx.tracker.goal().map(|e| e.position) {
            self.set_following(false, None);
            self.game.aim(Some(goal), GoalKind::Destination, ctx);
            return;
        }
        let under_descent = self.descent_goal(ctx);
        self.set_following(under_descent.is_some(), under_descent);
        self.game.aim(under_descent, GoalKind::UnderDescent, ctx);
    }

    pub fn update(&mut self, ctx: &mut TickContext) -> BehaviorOutput {
        BehaviorOutput::Trajectory(self.game.update(ctx))
    }

    /// The forecast landing, while the rover is farther from it than the
    /// hold distance (which grows with the time the CanSat still has to
    /// fall); `None` holds still.
    fn descent_goal(&self, ctx: &TickContext) -> Option<Point> {
        if !ctx.params.follow_descent {
            return None;
        }
        let forecast = ctx.landing?;
        let pose = ctx.pose?;
        let hold_m = ctx.params.follow_descent_hold_m
            + ctx.params.follow_descent_hold_per_s * forecast.seconds_ahead;
        // Hysteresis: a holding rover sets off again only once the
        // forecast has moved well away (it wanders by metres a second with
        // the gusts, and the rover would stop and go with it).
        let factor = if self.following { 1.0 } else { RESUME_FACTOR };
        (pose.position.distance(forecast.landing) > hold_m * factor).then_some(forecast.landing)
    }

    fn set_following(&mut self, following: bool, under: Option<Point>) {
        if following == self.following {
            return;
        }
        self.following = following;
        if let Some(p) = under.filter(|_| following) {
            tracing::info!(target: "controller", x = p.x, y = p.y, "following the descent toward its landing forecast");
        }
    }
}
