//! Which mission commands apply now. The server keeps a mirror of the
//! loop's command state (started, paused, E-STOP latched), moved by the
//! same rules the loop applies, under one lock that also covers the send:
//! commands reach the loop in the order the mirror saw them, so the mirror
//! never disagrees with the loop about what a command will do. A command
//! that would do nothing (start while running, resume while the E-STOP is
//! latched) is refused with its reason instead of being queued to be
//! ignored. The E-STOP itself and Abort always apply.

use rover::mission::MissionCommand;

/// The loop's command state as the commands sent so far leave it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommandGate {
    pub started: bool,
    pub paused: bool,
    pub estop: bool,
}

impl CommandGate {
    /// A mission that waits for Start, or one already running.
    pub fn new(wait_for_start: bool) -> Self {
        Self {
            started: !wait_for_start,
            paused: false,
            estop: false,
        }
    }

    /// The state after `cmd`, or why it does not apply now.
    pub fn apply(self, cmd: &MissionCommand) -> Result<Self, &'static str> {
        let mut next = self;
        match cmd {
            MissionCommand::Start => {
                if self.started {
                    return Err("the mission has already started");
                }
                next.started = true;
            }
            MissionCommand::Pause => {
                if !self.started {
                    return Err("the mission has not started: Start it first");
                }
                if self.paused {
                    return Err("the mission is already paused");
                }
                next.paused = true;
            }
            MissionCommand::Resume => {
                if self.estop {
                    return Err("the E-STOP is latched: clear it, then Resume");
                }
                if !self.started {
                    return Err("the mission has not started: Start it first");
                }
                if !self.paused {
                    return Err("the mission is not paused");
                }
                next.paused = false;
            }
            MissionCommand::Estop => next.estop = true,
            MissionCommand::EstopClear => {
                if !self.estop {
                    return Err("the E-STOP is not latched");
                }
                next.estop = false;
                // Clearing never restarts motion: a running mission stays
                // paused until an explicit Resume.
                if self.started {
                    next.paused = true;
                }
            }
            MissionCommand::Abort
            | MissionCommand::Note(_)
            | MissionCommand::SetMap(..)
            | MissionCommand::SetCalibration { .. } => {}
        }
        Ok(next)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clearing_the_estop_leaves_the_mission_paused_until_resume() {
        let g = CommandGate::new(false);
        let g = g.apply(&MissionCommand::Estop).expect("estop");
        assert_eq!(
            g.apply(&MissionCommand::Resume),
            Err("the E-STOP is latched: clear it, then Resume")
        );
        let g = g.apply(&MissionCommand::EstopClear).expect("clear");
        assert!(g.paused && !g.estop);
        assert_eq!(
            g.apply(&MissionCommand::EstopClear),
            Err("the E-STOP is not latched")
        );
        let g = g.apply(&MissionCommand::Resume).expect("resume");
        assert!(!g.paused);
    }

    #[test]
    fn commands_that_do_nothing_say_why() {
        let g = CommandGate::new(true);
        assert!(g.apply(&MissionCommand::Pause).is_err());
        assert!(g.apply(&MissionCommand::Resume).is_err());
        let g = g.apply(&MissionCommand::Start).expect("start");
        assert_eq!(
            g.apply(&MissionCommand::Start),
            Err("the mission has already started")
        );
        assert_eq!(
            g.apply(&MissionCommand::Resume),
            Err("the mission is not paused")
        );
        let g = g.apply(&MissionCommand::Pause).expect("pause");
        assert_eq!(
            g.apply(&MissionCommand::Pause),
            Err("the mission is already paused")
        );
        // The E-STOP and Abort always apply, latched or not.
        let g = g.apply(&MissionCommand::Estop).expect("estop");
        assert!(g.apply(&MissionCommand::Estop).is_ok());
        assert!(g.apply(&MissionCommand::Abort).is_ok());
    }
}
