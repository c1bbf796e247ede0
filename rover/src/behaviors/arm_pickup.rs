//! arm_pickup: the pickup cycle as a state machine (thesis 3.2.2.1). From
//! whatever the arm's position at the start (up, down or unknown) it is
//! lifted up; after a pause brought down over the CanSat; after another
//! pause lifted back up, hopefully with the payload. Then control passes
//! back to the controller. A move that does not finish in time is a fault.

use crate::devices::{ArmCommand, ArmPosition, Sensors};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ArmPickupConfig {
    /// Pause once up, before going down.
    pub pause_up_s: f64,
    /// Pause once down, to grab, before lifting.
    pub pause_down_s: f64,
    /// A move not confirmed within this long is a fault.
    pub move_timeout_s: f64,
}

impl Default for ArmPickupConfig {
    fn default() -> Self {
        Self {
            pause_up_s: 1.0,
            pause_down_s: 1.5,
            move_timeout_s: 6.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum PickupState {
    /// Not started.
    Idle,
    /// Lifting before the cycle (the arm was down or unknown).
    Raising,
    /// Up; pausing before going down.
    PauseUp,
    Lowering,
    /// Down; pausing to grab.
    PauseDown,
    Lifting,
    /// The cycle completed; the arm is up.
    Done,
    /// A move timed out, or the arm reported nothing.
    Fault,
}

impl PickupState {
    pub fn name(self) -> &'static str {
        match self {
            PickupState::Idle => "IDLE",
            PickupState::Raising => "RAISING",
            PickupState::PauseUp => "PAUSE_UP",
            PickupState::Lowering => "LOWERING",
            PickupState::PauseDown => "PAUSE_DOWN",
            PickupState::Lifting => "LIFTING",
            PickupState::Done => "DONE",
            PickupState::Fault => "FAULT",
        }
    }
}

#[derive(Debug, Clone)]
pub struct ArmPickup {
    cfg: ArmPickupConfig,
    state: PickupState,
    since: f64,
    last_position: ArmPosition,
}

impl ArmPickup {
    pub fn new(cfg: ArmPickupConfig) -> Self {
        Self {
            cfg,
            state: PickupState::Idle,
            since: 0.0,
            last_position: ArmPosition::Unknown,
        }
    }

    pub fn state(&self) -> PickupState {
        self.state
    }

    pub fn is_running(&self) -> bool {
        !matches!(
            self.state,
            PickupState::Idle | PickupState::Done | PickupState::Fault
        )
    }

    /// Back to Idle, ready for another cycle.
    pub fn reset(&mut self) {
        self.state = PickupState::Idle;
    }

    /// Advances the cycle. `run` asks for a pickup; with `run` false an
    /// idle machine stays idle. Returns the arm command to send this tick.
    pub fn update(&mut self, sensors: &Sensors, run: bool) -> Option<ArmCommand> {
        let now = sensors.now;
        if let Some(r) = sensors.arm.as_ref().filter(|r| r.valid) {
            self.last_position = r.value;
        }
        let pos = self.last_position;
        let elapsed = now - self.since;
        let timed_out = elapsed > self.cfg.move_timeout_s;
        let next = match self.state {
            PickupState::Idle if run => {
                if pos == ArmPosition::Up {
                    Some(PickupState::PauseUp)
                } else {
                    Some(PickupState::Raising)
                }
            }
            PickupState::Raising | PickupState::Lifting if pos == ArmPosition::Up => {
                Some(if self.state == PickupState::Raising {
                    PickupState::PauseUp
                } else {
                    PickupState::Done
                })
            }
            PickupState::Lowering if pos == ArmPosition::Down => Some(PickupState::PauseDown),
            PickupState::Raising | PickupState::Lowering | PickupState::Lifting if timed_out => {
                Some(PickupState::Fault)
            }
            PickupState::PauseUp if elapsed >= self.cfg.pause_up_s => Some(PickupState::Lowering),
            PickupState::PauseDown if elapsed >= self.cfg.pause_down_s => {
                Some(PickupState::Lifting)
            }
            _ => None,
        };
        if let Some(next) = next {
            if next == PickupState::Fault {
                tracing::warn!(target: "arm_pickup", during = self.state.name(), position = pos.name(), "arm move timed out");
            } else {
                tracing::info!(target: "arm_pickup", from = self.state.name(), to = next.name(), position = pos.name(), "pickup step");
            }
            self.state = next;
            self.since = now;
        }
        match self.state {
            PickupState::Raising | PickupState::Lifting => Some(ArmCommand::Up),
            PickupState::Lowering => Some(ArmCommand::Down),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::Reading;

    /// A fake arm that moves in `move_s` seconds to the last command.
    struct FakeArm {
        position: ArmPosition,
        target: Option<(ArmCommand, f64)>,
        move_s: f64,
    }

    impl FakeArm {
        fn sense(&mut self, now: f64) -> Sensors {
            if let Some((cmd, at)) = self.target {
                if now - at >= self.move_s {
                    self.position = match cmd {
                        ArmCommand::Up => ArmPosition::Up,
                        ArmCommand::Down => ArmPosition::Down,
                    };
                    self.target = None;
                } else {
                    self.position = ArmPosition::Moving;
                }
            }
            Sensors {
                now,
                arm: Some(Reading::valid(self.position, now)),
                ..Sensors::default()
            }
        }

        fn command(&mut self, cmd: Option<ArmCommand>, now: f64) {
            if let Some(cmd) = cmd {
                let already = matches!(
                    (cmd, self.position),
                    (ArmCommand::Up, ArmPosition::Up) | (ArmCommand::Down, ArmPosition::Down)
                );
                if !already && self.target.map(|t| t.0) != Some(cmd) {
                    self.target = Some((cmd, now));
                }
            }
        }
    }

    fn run_cycle(start: ArmPosition) -> Vec<PickupState> {
        let mut arm = FakeArm {
            position: start,
            target: None,
            move_s: 1.5,
        };
        let mut p = ArmPickup::new(ArmPickupConfig::default());
        let mut seen = vec![p.state()];
        for i in 0..300 {
            let now = f64::from(i) * 0.1;
            let sensors = arm.sense(now);
            let cmd = p.update(&sensors, true);
            arm.command(cmd, now);
            if seen.last() != Some(&p.state()) {
                seen.push(p.state());
            }
            if p.state() == PickupState::Done {
                break;
            }
        }
        seen
    }

    #[test]
    fn from_up_the_cycle_is_down_then_up() {
        use PickupState::*;
        assert_eq!(
            run_cycle(ArmPosition::Up),
            vec![Idle, PauseUp, Lowering, PauseDown, Lifting, Done]
        );
    }

    #[test]
    fn from_down_or_unknown_it_first_raises_the_arm() {
        use PickupState::*;
        let expected = vec![Idle, Raising, PauseUp, Lowering, PauseDown, Lifting, Done];
        assert_eq!(run_cycle(ArmPosition::Down), expected);
        assert_eq!(run_cycle(ArmPosition::Unknown), expected);
    }

    #[test]
    fn an_arm_that_never_moves_is_a_fault() {
        let mut p = ArmPickup::new(ArmPickupConfig::default());
        let stuck = |now| Sensors {
            now,
            arm: Some(Reading::valid(ArmPosition::Down, now)),
            ..Sensors::default()
        };
        assert_eq!(p.update(&stuck(0.0), true), Some(ArmCommand::Up));
        for i in 1..100 {
            p.update(&stuck(f64::from(i) * 0.1), true);
        }
        assert_eq!(p.state(), PickupState::Fault);
        assert!(!p.is_running());
        p.reset();
        assert_eq!(p.state(), PickupState::Idle);
        assert_eq!(
            p.update(&stuck(20.0), false),
            None,
            "idle without a request"
        );
    }
}
