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

    pub fn update(&mut self, ctx: &mut TickContext) -> BehaviorOutput {
        let goal = ctx.tracker.goal().map(|e| e.position);
        BehaviorOutput::Trajectory(self.game.update(goal, ctx))
    }
}
