//! Abstract behaviour 1, the long game out (thesis 3.2.2.2): drive to the
//! beacon's estimate of the CanSat, holding still until the tracker's
//! data is GOOD and while the rover waits at the estimate.

use super::abstract_behaviors::AbstractBehavior;
use super::long_game::{LongGame, RouteSource};
use super::tick_context::TickContext;
use super::BehaviorOutput;

#[derive(Debug)]
pub(super) struct LongGameOut {
    game: LongGame,
}

impl LongGameOut {
    pub fn new() -> Self {
        Self {
            game: LongGame::new(AbstractBehavior::LongGameOut),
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
        let goal = ctx.tracker.goal().map(|e| e.position);
        self.game.aim(goal, ctx);
    }

    pub fn update(&mut self, ctx: &mut TickContext) -> BehaviorOutput {
        BehaviorOutput::Trajectory(self.game.update(ctx))
    }
}
