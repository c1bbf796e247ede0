//! How the controller runs one step of the active abstract behaviour
//! (`Step`: `enter` and `aim` before the observing behaviours update,
//! `update` after), lending it a `TickContext` and applying the
//! `Requests` it made of the beliefs once the step returns.

use super::*;

/// The two steps of an abstract behaviour's tick, around the observing
/// behaviours' update (`Controller::observe`).
#[derive(Debug, Clone, Copy)]
pub(super) enum Step {
    /// `enter` when it just became active, then `aim`: what the observing
    /// behaviours follow this tick (the route), and a new A* search.
    Aim { entering: bool },
    /// `update`: the phase machine and fusion, from the observed outputs.
    Update,
}

impl Controller {
    /// One step of the active abstract behaviour, then what it asked of
    /// the beliefs. Only `Step::Update` gives an output.
    pub(super) fn run_abstract(
        &mut self,
        behavior: AbstractBehavior,
        step: Step,
        sensors: &Sensors,
        outputs: &mut PrimitiveOutputs,
    ) -> Option<BehaviorOutput> {
        let now = self.now;
        let mut ctx = TickContext {
            now,
            sensors,
            pose: self.pose,
            heading_distrusted: self.pose_estimator.heading_source() == HeadingSource::GpsCourse,
            tasks: &self.tasks,
            params: &self.params,
            weights: &self.weights,
            flag: self.mission.flag,
            tracker: &self.waypoint_tracker,
            wind: self.descent_wind.estimate(),
            landing: self.landing_forecast.forecast(),
            astar: &mut self.astar,
            waypoint_attract: &mut self.waypoint_attract,
            camera_attract: &mut self.camera_attract,
            arm_pickup: &mut self.arm_pickup,
            dwelling: self.dwell_since.is_some(),
            no_path_since: &mut self.no_path_since,
            outputs,
            requests: Requests::default(),
        };
        let output = match (behavior, step) {
            (AbstractBehavior::LongGameOut, Step::Aim { entering }) => {
                if entering {
                    self.long_game_out.enter(&mut ctx);
                }
                self.long_game_out.aim(&mut ctx);
                None
            }
            (AbstractBehavior::ShortGame, Step::Aim { entering }) => {
                if entering {
                    self.short_game.enter(&mut ctx);
                }
                self.short_game.aim(&mut ctx);
                None
            }
            (AbstractBehavior::LongGameHome, Step::Aim { entering }) => {
                if entering {
                    self.long_game_home.enter(&mut ctx);
                }
                self.long_game_home.aim(&mut ctx);
                None
            }
            (AbstractBehavior::LongGameOut, Step::Update) => {
                Some(self.long_game_out.update(&mut ctx))
            }
            (AbstractBehavior::ShortGame, Step::Update) => Some(self.short_game.update(&mut ctx)),
            (AbstractBehavior::LongGameHome, Step::Update) => {
                Some(self.long_game_home.update(&mut ctx))
            }
        };
        let requests = ctx.requests;
        if requests.no_path {
            self.hold_for_a_path(behavior, now);
        }
        if let Some(why) = requests.acquired {
            self.believe_acquired(now, why);
        }
        if let Some(reason) = requests.give_up {
            self.give_up(reason, now);
        }
        output
    }
}
