//! Abstract behaviour 3, the long game home (thesis 3.2.2.2): drive to the
//! flag, with the CanSat or without it once it was given up.

use super::abstract_behaviors::AbstractBehavior;
use super::long_game::{GoalKind, LongGame, RouteSource};
use super::tick_context::TickContext;
use super::BehaviorOutput;

#[derive(Debug)]
pub(super) struct LongGameHome {
    game: LongGame,
}

impl LongGameHome {
    pub fn new() -> Self {
        Self {
            game: LongGame::new(AbstractBehavior::LongGameHome),
        }
    }

    pub fn route_source(&self) -> RouteSource {
        self.game.route_source()
    }

    pub fn enter(&mut self, ctx: &mut TickContext) {
        ctx.reset_route();
    }

    /// Plans toward the goal and sets the route (see `LongGame::aim`).
    pub fn aim(&mut self, ctx: &mut TickContext) {
        let goal = ctx.flag;
        self.game.aim(goal, GoalKind::Destination, ctx);
    }

    pub fn update(&mut self, ctx: &mut TickContext) -> BehaviorOutput {
        BehaviorOutput::Trajectory(self.game.update(ctx))
    }
}
