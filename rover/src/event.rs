//! The run's turning points, one name each. A log record that marks one
//! carries `event = "<name>"`; the ground station forwards those (and every
//! warning and error) to all viewers, and the console reacts to the name,
//! never to a message's wording, which stays free to change.
//! docs/api.md lists every event and its fields.

/// A turning point of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Event {
    /// The run's log opened (fields: `run_id`, `seed`, `label`, `config`).
    RunStarted,
    /// The run's summary is written (fields: the summary's figures).
    RunEnded,
    /// Another abstract behaviour took over (`from`, `to`, `holding`).
    BehaviorChanged,
    /// The controller ended the mission (`outcome`, `reason`, `t`).
    MissionEnded,
    /// The operator's E-STOP holds the rover.
    EstopLatched,
    /// The operator cleared the E-STOP.
    EstopCleared,
    /// The controller believes it holds the CanSat (`reason`, `t`).
    CansatAcquired,
    /// Holding still while the planner finds no path (re-planning).
    NoPath,
    /// The planner found a path again.
    PathFound,
    /// No path to the flag: the rover cannot get home.
    FlagUnreachable,
    /// The CanSat was given up (`reason`): the rover goes home without it.
    CansatGivenUp,
    /// A device was lost mid-mission (`device`): the mission configures itself again without it.
    DeviceLost,
    /// The carried CanSat's beacon is far from the rover (`distance_m`): it is not aboard.
    CansatLost,
    /// The heading now comes from another source (`source`, `why`).
    HeadingSource,
    /// The fence guard overrode a command that would enter a no-go cell.
    FenceBreachAhead,
    /// The rover is inside a no-go cell: the fence guard drives it out.
    FenceInside,
    /// The run's final verdict (`outcome`, `reason`), after the world's truth.
    MissionOutcome,
}

impl Event {
    pub const ALL: [Event; 17] = [
        Event::RunStarted,
        Event::RunEnded,
        Event::BehaviorChanged,
        Event::MissionEnded,
        Event::EstopLatched,
        Event::EstopCleared,
        Event::CansatAcquired,
        Event::NoPath,
        Event::PathFound,
        Event::FlagUnreachable,
        Event::CansatGivenUp,
        Event::DeviceLost,
        Event::CansatLost,
        Event::HeadingSource,
        Event::FenceBreachAhead,
        Event::FenceInside,
        Event::MissionOutcome,
    ];

    /// The `event` field's value.
    pub fn name(self) -> &'static str {
        match self {
            Event::RunStarted => "run_started",
            Event::RunEnded => "run_ended",
            Event::BehaviorChanged => "behavior_changed",
            Event::MissionEnded => "mission_ended",
            Event::EstopLatched => "estop_latched",
            Event::EstopCleared => "estop_cleared",
            Event::CansatAcquired => "cansat_acquired",
            Event::NoPath => "no_path",
            Event::PathFound => "path_found",
            Event::FlagUnreachable => "flag_unreachable",
            Event::CansatGivenUp => "cansat_given_up",
            Event::DeviceLost => "device_lost",
            Event::CansatLost => "cansat_lost",
            Event::HeadingSource => "heading_source",
            Event::FenceBreachAhead => "fence_breach_ahead",
            Event::FenceInside => "fence_inside",
            Event::MissionOutcome => "mission_outcome",
        }
    }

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
