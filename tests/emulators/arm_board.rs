//! The arm on its BS2pe bridge board (docs/devices.md): single ASCII
//! characters, no line end needed. `1` starts the arm up (`U\r\n`), `2`
//! down (`D\r\n`), `3` asks the status (`UP`, `DOWN`, `MOVING` or `FAULT`
//! when a limit switch was not reached within 5 s of the move's start).
//! Line ends are ignored; any other character is counted and ignored.
//!
//! The mechanism behind the board is a trait: a timed stand-alone arm
//! here, the simulated world's arm in the hardware-in-the-loop harness.

use super::runner::SerialDevice;
use rover::devices::{ArmCommand, ArmPosition};
use std::time::{Duration, Instant};

/// A move that has not reached its limit switch by then is a fault.
pub const LIMIT_TIMEOUT: Duration = Duration::from_secs(5);

/// What drives the arm and reads its limit switches.
pub trait ArmMechanism: Send + 'static {
    fn command(&mut self, cmd: ArmCommand);
    fn position(&mut self) -> ArmPosition;
}

/// An arm that takes `move_time` between its limits; a jammed one never
/// gets there.
#[derive(Debug, Clone)]
pub struct TimedArm {
    move_time: Duration,
    /// 0 = up, 1 = down.
    travel: f64,
    target: f64,
    updated: Instant,
    pub jammed: bool,
}

impl TimedArm {
    pub fn new(move_time: Duration) -> Self {
        Self {
            move_time,
            travel: 0.0,
            target: 0.0,
            updated: Instant::now(),
            jammed: false,
        }
    }

    fn advance(&mut self) {
        let now = Instant::now();
        let dt = now.duration_since(self.updated).as_secs_f64();
        self.updated = now;
        if self.jammed {
            return;
        }
        let step = dt / self.move_time.as_secs_f64().max(1e-6);
        self.travel += (self.target - self.travel).clamp(-step, step);
    }
}

impl ArmMechanism for TimedArm {
    fn command(&mut self, cmd: ArmCommand) {
        self.advance();
        self.target = match cmd {
            ArmCommand::Up => 0.0,
            ArmCommand::Down => 1.0,
        };
    }

    fn position(&mut self) -> ArmPosition {
        self.advance();
        if self.travel != self.target {
            ArmPosition::Moving
        } else if self.travel == 0.0 {
            ArmPosition::Up
        } else {
            ArmPosition::Down
        }
    }
}

pub struct ArmBoard {
    mechanism: Box<dyn ArmMechanism>,
    move_started: Option<Instant>,
    /// Characters that were not a command.
    pub ignored: u64,
    /// Commands received, in order (`1`, `2`, `3`).
    pub commands: Vec<u8>,
    /// While true the board answers nothing.
    pub silent: bool,
}

impl std::fmt::Debug for ArmBoard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmBoard")
            .field("commands", &self.commands.len())
            .field("ignored", &self.ignored)
            .finish_non_exhaustive()
    }
}

impl ArmBoard {
    pub fn new(mechanism: Box<dyn ArmMechanism>) -> Self {
        Self {
            mechanism,
            move_started: None,
            ignored: 0,
            commands: Vec::new(),
            silent: false,
        }
    }

    fn status(&mut self, now: Instant) -> &'static str {
        match self.mechanism.position() {
            ArmPosition::Up => "UP",
            ArmPosition::Down => "DOWN",
            ArmPosition::Moving
                if self
                    .move_started
                    .is_some_and(|t| now.duration_since(t) > LIMIT_TIMEOUT) =>
            {
                "FAULT"
            }
            ArmPosition::Moving => "MOVING",
            ArmPosition::Unknown => "FAULT",
        }
    }
}

impl SerialDevice for ArmBoard {
    fn receive(&mut self, bytes: &[u8], now: Instant, out: &mut Vec<u8>) {
        for &b in bytes {
            let reply = match b {
                b'1' | b'2' => {
                    let (cmd, ack) = if b == b'1' {
                        (ArmCommand::Up, "U")
                    } else {
                        (ArmCommand::Down, "D")
                    };
                    self.mechanism.command(cmd);
                    self.move_started = Some(now);
                    ack
                }
                b'3' => self.status(now),
                b'\r' | b'\n' => continue,
                _ => {
                    self.ignored += 1;
                    continue;
                }
            };
            self.commands.push(b);
            if !self.silent {
                out.extend_from_slice(reply.as_bytes());
                out.extend_from_slice(b"\r\n");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulators::runner::Emulator;
    use crate::emulators::test_support::{scratch, Client};

    fn spawn(label: &str, arm: TimedArm) -> (Emulator<ArmBoard>, Client, std::path::PathBuf) {
        let dir = scratch(label);
        let emu = Emulator::spawn(&dir, "arm", ArmBoard::new(Box::new(arm))).expect("emulator");
        let c = Client::open(emu.link(), 9600);
        (emu, c, dir)
    }

    fn status(c: &mut Client) -> String {
        c.send(b"3");
        c.read_line()
    }

    #[test]
    fn moves_down_and_up_taking_its_time_and_reports_each_state() {
        let (emu, mut c, dir) = spawn("arm", TimedArm::new(Duration::from_secs(1)));
        assert_eq!(status(&mut c), "UP");
        c.send(b"2");
        assert_eq!(c.read_line(), "D");
        assert_eq!(status(&mut c), "MOVING");
        let mut last = String::new();
        while last != "DOWN" {
            last = status(&mut c);
            assert!(last == "MOVING" || last == "DOWN", "{last}");
        }
        // Line ends are fine; other characters are ignored.
        c.send(b"1\r\n");
        assert_eq!(c.read_line(), "U");
        c.send(b"x9");
        while status(&mut c) != "UP" {}
        assert_eq!(emu.device().ignored, 2);
        assert_eq!(&emu.device().commands[..3], b"323");
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn a_limit_switch_not_reached_within_five_seconds_is_a_fault() {
        let mut arm = TimedArm::new(Duration::from_millis(300));
        arm.jammed = true;
        let (_emu, mut c, dir) = spawn("arm-jam", arm);
        c.send(b"2");
        assert_eq!(c.read_line(), "D");
        assert_eq!(status(&mut c), "MOVING");
        std::thread::sleep(LIMIT_TIMEOUT + Duration::from_millis(200));
        assert_eq!(status(&mut c), "FAULT");
        let _ = std::fs::remove_dir_all(dir);
    }
}
