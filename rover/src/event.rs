//! The run's turning points, one name each. A log record that marks one
//! carries `event = "<name>"`; the ground station forwards those (and every
//! warning and error) to all viewers, and the console reacts to the name,
//! never to a message's wording, which stays free to change.
//! docs/api.md lists every event and its fields.

/// Declares `Event` with `ALL` and `name()` from one list, so that no
/// variant can be left out of either (tests/integration/events.rs runs
/// every entry of `ALL`).
macro_rules! events {
    ($($(#[$doc:meta])* $variant:ident = $name:literal,)*) => {
        /// A turning point of a run.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Event {
            $($(#[$doc])* $variant,)*
        }

        impl Event {
            /// Every event, in the order declared.
            pub const ALL: [Event; [$($name),*].len()] = [$(Event::$variant),*];

            /// The `event` field's value.
            pub fn name(self) -> &'static str {
                match self {
                    $(Event::$variant => $name,)*
                }
            }
        }
    };
}

events! {
    /// The run's log opened (fields: `run_id`, `seed`, `label`, `config`).
    RunStarted = "run_started",
    /// The run's summary is written (fields: the summary's figures).
    RunEnded = "run_ended",
    /// Another abstract behaviour took over (`from`, `to`, `holding`).
    BehaviorChanged = "behavior_changed",
    /// The controller ended the mission (`outcome`, `reason`, `t`).
    MissionEnded = "mission_ended",
    /// The operator's E-STOP holds the rover.
    EstopLatched = "estop_latched",
    /// The operator cleared the E-STOP.
    EstopCleared = "estop_cleared",
    /// The controller believes it holds the CanSat (`reason`, `t`).
    CansatAcquired = "cansat_acquired",
    /// Holding still while the planner finds no path (re-planning).
    NoPath = "no_path",
    /// The planner found a path again.
    PathFound = "path_found",
    /// No path to the flag: the rover cannot get home.
    FlagUnreachable = "flag_unreachable",
    /// The CanSat was given up (`reason`, `t`): the rover goes home without it.
    CansatGivenUp = "cansat_given_up",
    /// A device was lost mid-mission (`device`): the mission configures itself again without it.
    DeviceLost = "device_lost",
    /// The carried CanSat's beacon is far from the rover (`distance_m`): it is not aboard.
    CansatLost = "cansat_lost",
    /// The heading now comes from another source (`source`, `why`, `offset_deg`, `t`).
    HeadingSource = "heading_source",
    /// At rest at the start, the compass disagrees with the surveyed start bearing (`by_deg`, `hold_s`, `t`): the rover holds.
    StartBearingDisagrees = "start_bearing_disagrees",
    /// The fence guard overrode a command that would enter a no-go cell.
    FenceBreachAhead = "fence_breach_ahead",
    /// The rover is inside a no-go cell: the fence guard drives it out.
    FenceInside = "fence_inside",
    /// The run's final verdict (`outcome`, `reason`), after the world's truth.
    MissionOutcome = "mission_outcome",
}

impl Event {
    pub fn from_name(name: &str) -> Option<Event> {
        Event::ALL.into_iter().find(|e| e.name() == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_distinct_and_parse_back() {
        for e in Event::ALL {
            assert_eq!(Event::from_name(e.name()), Some(e));
        }
        let names: std::collections::BTreeSet<_> = Event::ALL.map(Event::name).into();
        assert_eq!(names.len(), Event::ALL.len());
    }
}
