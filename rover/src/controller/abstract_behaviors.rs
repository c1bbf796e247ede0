//! Abstract behaviours 1, 2 and 3 (thesis 3.2.2.2) and the rule that picks
//! the one that runs: the first whose preconditions hold. Their
//! preconditions are mutually exclusive and together cover every state the
//! self-configured tasks allow; a test enumerates them all.
//!
//! - 1: long game out: drive to the CanSat's estimate (holding still while
//!   the beacon is not yet GOOD).
//! - 2: short game: blob-track the parachute and pick it up.
//! - 3: long game home: drive to the flag (with the CanSat, or without it
//!   once it was given up).

use super::preconditions::Preconditions;
use super::self_config::{Acquisition, Tasks};
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub enum AbstractBehavior {
    LongGameOut = 1,
    ShortGame = 2,
    LongGameHome = 3,
}

impl AbstractBehavior {
    pub fn number(self) -> u8 {
        self as u8
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Selection {
    Active(AbstractBehavior),
    Finished,
    /// No abstract behaviour's preconditions hold: an error stop.
    NoBehavior,
}

/// Whether the task is complete.
pub fn finished(p: &Preconditions, tasks: &Tasks) -> bool {
    tasks.nothing_to_do
        || ((p.cansat_acquired || p.abandoned) && (p.at_flag || !tasks.long_game_home))
}

/// Behaviour 2 runs near the CanSat, or whenever there is no long game to
/// get there; an arm-only rover runs it to pick up what is in front of it.
fn short_game_applies(p: &Preconditions, tasks: &Tasks) -> bool {
    (tasks.short_game && (p.near_cansat || !tasks.long_game_out))
        || matches!(
            tasks.acquisition,
            Acquisition::ArmInPlace | Acquisition::TrackInPlace
        )
}

/// Each abstract behaviour's own precondition, in priority order.
pub fn preconditions_hold(b: AbstractBehavior, p: &Preconditions, tasks: &Tasks) -> bool {
    if p.finished {
        return false;
    }
    match b {
        AbstractBehavior::LongGameOut => {
            !p.cansat_acquired
                && !p.abandoned
                && tasks.long_game_out
                && !short_game_applies(p, tasks)
        }
        AbstractBehavior::ShortGame => {
            !p.cansat_acquired && !p.abandoned && short_game_applies(p, tasks)
        }
        AbstractBehavior::LongGameHome => {
            (p.cansat_acquired || p.abandoned) && !p.at_flag && tasks.long_game_home
        }
    }
}

/// The thesis's main-loop rule: `finished` ends the loop; otherwise the
/// first abstract behaviour whose preconditions hold runs.
pub fn select(p: &Preconditions, tasks: &Tasks) -> Selection {
    if p.finished {
        return Selection::Finished;
    }
    [
        AbstractBehavior::LongGameOut,
        AbstractBehavior::ShortGame,
        AbstractBehavior::LongGameHome,
    ]
    .into_iter()
    .find(|b| preconditions_hold(*b, p, tasks))
    .map_or(Selection::NoBehavior, Selection::Active)
}

/// Whether a task set acquires the CanSat at all, or assumes it from the start.
pub fn acquisition_assumed_at_start(tasks: &Tasks) -> bool {
    tasks.acquisition == Acquisition::NotPart
}

#[cfg(test)]
mod tests {
    use super::super::config::TaskRequest;
    use super::super::self_config::{infer, Resources};
    use super::*;
    use crate::devices::DeviceKind;

    /// Every device subset x every combination of precondition facts: exactly
    /// one of {finished, 1, 2, 3} holds, as long as the facts are ones the
    /// controller can produce for that task set.
    #[test]
    fn preconditions_are_exclusive_and_cover_every_state() {
        for mask in 0u32..(1 << DeviceKind::ALL.len()) {
            let devices = DeviceKind::ALL
                .iter()
                .enumerate()
                .filter(|(i, _)| mask & (1 << i) != 0)
                .map(|(_, k)| *k)
                .collect();
            let tasks = infer(&Resources {
                devices,
                requested: TaskRequest {
                    arm: true,
                    astar: true,
                    behaviors: None,
                },
                map_loaded: true,
                flag_known: true,
            });
            for facts in 0u32..64 {
                let bit = |i: u32| facts & (1 << i) != 0;
                let mut p = Preconditions {
                    cansat_acquired: bit(0) || acquisition_assumed_at_start(&tasks),
                    beacon_good: bit(1),
                    near_cansat: bit(2),
                    at_cansat: bit(3) && bit(2),
                    at_flag: bit(4),
                    abandoned: bit(5),
                    finished: false,
                };
                p.finished = finished(&p, &tasks);
                let holding: Vec<AbstractBehavior> = [
                    AbstractBehavior::LongGameOut,
                    AbstractBehavior::ShortGame,
                    AbstractBehavior::LongGameHome,
                ]
                .into_iter()
                .filter(|b| preconditions_hold(*b, &p, &tasks))
                .collect();
                let count = holding.len() + usize::from(p.finished);
                assert_eq!(
                    count, 1,
                    "mask {mask:07b} facts {facts:06b} tasks {tasks:?}: {holding:?} finished {}",
                    p.finished
                );
            }
        }
    }

    #[test]
    fn long_game_sequence() {
        let tasks = infer(&Resources {
            devices: [
                DeviceKind::Drive,
                DeviceKind::Gps,
                DeviceKind::Compass,
                DeviceKind::Beacon,
            ]
            .into_iter()
            .collect(),
            requested: TaskRequest {
                arm: false,
                astar: true,
                behaviors: None,
            },
            map_loaded: true,
            flag_known: true,
        });
        let mut p = Preconditions::default();
        assert_eq!(
            select(&p, &tasks),
            Selection::Active(AbstractBehavior::LongGameOut)
        );
        p.beacon_good = true;
        p.near_cansat = true;
        assert_eq!(
            select(&p, &tasks),
            Selection::Active(AbstractBehavior::LongGameOut),
            "no camera: stays 1"
        );
        p.cansat_acquired = true;
        assert_eq!(
            select(&p, &tasks),
            Selection::Active(AbstractBehavior::LongGameHome)
        );
        p.at_flag = true;
        p.finished = finished(&p, &tasks);
        assert_eq!(select(&p, &tasks), Selection::Finished);
        // Dropped it on the way home: back to 1, whatever came before.
        let p = Preconditions {
            beacon_good: true,
            at_flag: true,
            ..Preconditions::default()
        };
        assert_eq!(
            select(&p, &tasks),
            Selection::Active(AbstractBehavior::LongGameOut)
        );
    }
}
