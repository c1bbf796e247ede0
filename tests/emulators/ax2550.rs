//! A RoboteQ AX2550 motor controller as docs/devices.md describes its
//! RS-232 side: ten carriage returns switch an R/C-configured controller
//! to RS-232 mode (`OK`); in RS-232 mode every character is echoed,
//! commands end with `\r`, `!A/!a/!B/!b` with two hex digits `00`-`7F`
//! set a channel and are acknowledged `+`, anything malformed `-`; `?E`
//! and `?A` answer two lines of two hex digits; and the watchdog zeroes
//! both channels after 1 s without a character, sending `W` every second
//! while it holds them there.
//!
//! The controller's own lines (`OK`, `+`, `-`, query values) end with
//! `\r`, like the commands it reads. Channel 1 is the speed and channel 2
//! the steering (mixed mode; `!B` forward turns left), so the current
//! channels read back as a normalised `DriveCommand`.

use super::runner::SerialDevice;
use rover::devices::DriveCommand;
use std::time::{Duration, Instant};

/// The watchdog's delay and the period of its `W` reports.
pub const WATCHDOG: Duration = Duration::from_secs(1);
/// Longer commands than this are malformed (the longest is `!Ann`).
const MAX_COMMAND: usize = 16;

/// How the controller is configured at power-on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartMode {
    /// R/C or analog input: serial input is ignored until ten `\r`.
    RcOrAnalog,
    /// Already in RS-232 mode: every character is echoed.
    Rs232,
}

/// What became of one command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Acknowledged with `+`.
    Accepted,
    /// Answered `-`: the command was lost.
    Refused,
    /// `?E` or `?A`, answered with values.
    Query,
}

/// A command line as the controller received it.
#[derive(Debug, Clone, PartialEq)]
pub struct Received {
    pub at: Instant,
    /// The bytes before `\r`, lossily as text.
    pub text: String,
    pub verdict: Verdict,
}

#[derive(Debug)]
pub struct Ax2550 {
    rs232: bool,
    returns_in_a_row: u32,
    line: Vec<u8>,
    /// Channel values, -127..=127 (upper-case letter positive).
    ch1: i32,
    ch2: i32,
    last_char_at: Option<Instant>,
    watchdog_stopped: bool,
    next_w_at: Option<Instant>,
    /// Every command line received, in order.
    pub received: Vec<Received>,
    /// Times the watchdog stopped the motors.
    pub watchdog_trips: u32,
    /// Main battery and internal 12 V supply, volts (answered to `?E`).
    pub battery_v: f64,
    pub internal_v: f64,
    /// Motor current at full scale, amps (`?A` scales it by each channel).
    pub full_scale_amps: f64,
}

impl Ax2550 {
    pub fn new(mode: StartMode) -> Self {
        Self {
            rs232: mode == StartMode::Rs232,
            returns_in_a_row: 0,
            line: Vec::new(),
            ch1: 0,
            ch2: 0,
            last_char_at: None,
            watchdog_stopped: false,
            next_w_at: None,
            received: Vec::new(),
            watchdog_trips: 0,
            battery_v: 24.0,
            internal_v: 12.0,
            full_scale_amps: 40.0,
        }
    }

    pub fn in_rs232_mode(&self) -> bool {
        self.rs232
    }

    /// The channels as raw values (-127..=127).
    pub fn channels(&self) -> (i32, i32) {
        (self.ch1, self.ch2)
    }

    /// The channels as the normalised command that would set them.
    pub fn drive_command(&self) -> DriveCommand {
        DriveCommand {
            speed: f64::from(self.ch1) / 127.0,
            turn: f64::from(self.ch2) / 127.0,
        }
    }

    /// The watchdog holds the motors stopped.
    pub fn watchdog_stopped(&self) -> bool {
        self.watchdog_stopped
    }

    /// Commands acknowledged `+` so far.
    pub fn accepted(&self) -> usize {
        self.count(Verdict::Accepted)
    }

    /// Commands answered `-` so far.
    pub fn refused(&self) -> usize {
        self.count(Verdict::Refused)
    }

    fn count(&self, v: Verdict) -> usize {
        self.received.iter().filter(|r| r.verdict == v).count()
    }

    fn execute(&mut self, now: Instant, out: &mut Vec<u8>) {
        let line = std::mem::take(&mut self.line);
        if line.is_empty() {
            // A bare return (the ten that enter RS-232 mode, or a resync).
            return;
        }
        let text = String::from_utf8_lossy(&line).into_owned();
        let verdict = match line.as_slice() {
            [b'?', b'E'] => {
                let main = (self.battery_v * 256.0 / 55.0).round().clamp(0.0, 255.0) as u8;
                let internal = (self.internal_v * 256.0 / 28.5).round().clamp(0.0, 255.0) as u8;
                out.extend_from_slice(format!("{main:02X}\r{internal:02X}\r").as_bytes());
                Verdict::Query
            }
            [b'?', b'A'] => {
                let amps = |ch: i32| {
                    (f64::from(ch.abs()) / 127.0 * self.full_scale_amps)
                        .round()
                        .clamp(0.0, 255.0) as u8
                };
                out.extend_from_slice(
                    format!("{:02X}\r{:02X}\r", amps(self.ch1), amps(self.ch2)).as_bytes(),
                );
                Verdict::Query
            }
            [b'!', letter, hi, lo] => match (channel_sign(*letter), hex_value(*hi, *lo)) {
                (Some((channel, sign)), Some(v)) if v <= 0x7F => {
                    let value = sign * i32::from(v);
                    if channel == 1 {
                        self.ch1 = value;
                    } else {
                        self.ch2 = value;
                    }
                    out.extend_from_slice(b"+\r");
                    Verdict::Accepted
                }
                _ => {
                    out.extend_from_slice(b"-\r");
                    Verdict::Refused
                }
            },
            _ => {
                out.extend_from_slice(b"-\r");
                Verdict::Refused
            }
        };
        self.received.push(Received {
            at: now,
            text,
            verdict,
        });
    }
}

/// `A` -> channel 1 forward, `a` reverse, `B`/`b` channel 2.
fn channel_sign(letter: u8) -> Option<(u8, i32)> {
    match letter {
        b'A' => Some((1, 1)),
        b'a' => Some((1, -1)),
        b'B' => Some((2, 1)),
        b'b' => Some((2, -1)),
        _ => None,
    }
}

fn hex_value(hi: u8, lo: u8) -> Option<u8> {
    let d = |c: u8| (c as char).to_digit(16).map(|v| v as u8);
    Some(d(hi)? * 16 + d(lo)?)
}

impl SerialDevice for Ax2550 {
    fn receive(&mut self, bytes: &[u8], now: Instant, out: &mut Vec<u8>) {
        for &b in bytes {
            if !self.rs232 {
                // R/C mode: the serial line only listens for the switch.
                if b == b'\r' {
                    self.returns_in_a_row += 1;
                    if self.returns_in_a_row >= 10 {
                        self.rs232 = true;
                        self.last_char_at = Some(now);
                        out.extend_from_slice(b"OK\r");
                    }
                } else {
                    self.returns_in_a_row = 0;
                }
                continue;
            }
            self.last_char_at = Some(now);
            if self.watchdog_stopped {
                // Characters re-arm the watchdog; the motors stay at zero
                // until a command sets them.
                self.watchdog_stopped = false;
                self.next_w_at = None;
            }
            out.push(b);
            if b == b'\r' {
                self.execute(now, out);
            } else if self.line.len() <= MAX_COMMAND {
                self.line.push(b);
            }
        }
    }

    fn tick(&mut self, now: Instant, out: &mut Vec<u8>) {
        let Some(last) = self.last_char_at.filter(|_| self.rs232) else {
            return;
        };
        if !self.watchdog_stopped {
            if now.duration_since(last) >= WATCHDOG {
                self.watchdog_stopped = true;
                self.watchdog_trips += 1;
                self.ch1 = 0;
                self.ch2 = 0;
                out.push(b'W');
                self.next_w_at = Some(now + WATCHDOG);
            }
        } else if self.next_w_at.is_some_and(|t| now >= t) {
            out.push(b'W');
            self.next_w_at = Some(now + WATCHDOG);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulators::runner::Emulator;
    use crate::emulators::test_support::{scratch, Client};

    fn spawn(label: &str, mode: StartMode) -> (Emulator<Ax2550>, Client, std::path::PathBuf) {
        let dir = scratch(label);
        let emu = Emulator::spawn(&dir, "drive", Ax2550::new(mode)).expect("emulator");
        let client = Client::open(emu.link(), 9600);
        (emu, client, dir)
    }

    #[test]
    fn ten_returns_switch_an_rc_controller_to_rs232_and_it_answers_ok() {
        let (emu, mut c, dir) = spawn("ax-ok", StartMode::RcOrAnalog);
        // In R/C mode a command is ignored: no echo, no answer.
        c.send(b"!A10\r");
        assert_eq!(c.read_for(Duration::from_millis(200)), b"");
        c.send(&[b'\r'; 10]);
        assert_eq!(c.read_until(b"OK\r"), b"OK\r");
        assert!(emu.device().in_rs232_mode());
        // Now in RS-232 mode, returns are echoed.
        c.send(b"\r");
        assert_eq!(c.read_until(b"\r"), b"\r");
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn commands_are_echoed_and_acknowledged_and_set_the_mixed_mode_channels() {
        let (emu, mut c, dir) = spawn("ax-cmd", StartMode::Rs232);
        c.send(b"!A40\r");
        assert_eq!(c.read_until(b"+\r"), b"!A40\r+\r");
        c.send(b"!b7F\r");
        assert_eq!(c.read_until(b"+\r"), b"!b7F\r+\r");
        let cmd = emu.device().drive_command();
        assert!((cmd.speed - 64.0 / 127.0).abs() < 1e-12, "{cmd:?}");
        assert_eq!(cmd.turn, -1.0, "b is clockwise: to the right");
        c.send(b"!a00\r");
        c.read_until(b"+\r");
        assert_eq!(emu.device().channels(), (0, -127));
        // Lower-case hex is hex too.
        c.send(b"!B7f\r");
        c.read_until(b"+\r");
        assert_eq!(emu.device().channels(), (0, 127));
        let received: Vec<_> = emu
            .device()
            .received
            .iter()
            .map(|r| r.text.clone())
            .collect();
        assert_eq!(received, ["!A40", "!b7F", "!a00", "!B7f"]);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn malformed_commands_are_answered_minus_and_change_nothing() {
        let (emu, mut c, dir) = spawn("ax-bad", StartMode::Rs232);
        c.send(b"!A20\r");
        c.read_until(b"+\r");
        for bad in [
            &b"!A80\r"[..],  // above 7F
            b"!C10\r",       // no such channel
            b"!A1\r",        // one digit
            b"!AG0\r",       // not hex
            b"!A1234\r",     // too long
            b"hello\r",      // not a command
            b"!A\xC1\xB0\r", // high-bit bytes (a parity error on 7E1)
        ] {
            c.send(bad);
            let mut expect = bad.to_vec();
            expect.extend_from_slice(b"-\r");
            assert_eq!(
                c.read_until(b"-\r"),
                expect,
                "{:?}",
                String::from_utf8_lossy(bad)
            );
        }
        assert_eq!(emu.device().channels(), (32, 0));
        let d = emu.device();
        assert_eq!((d.accepted(), d.refused()), (1, 7));
        drop(d);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn queries_answer_battery_volts_and_motor_amps_as_two_hex_lines() {
        let (emu, mut c, dir) = spawn("ax-query", StartMode::Rs232);
        c.send(b"?E\r");
        // 24 V: 24 * 256 / 55 = 111.7 -> 0x70; 12 V: 12 * 256 / 28.5 = 107.8 -> 0x6C.
        assert_eq!(c.read_until(b"6C\r"), b"?E\r70\r6C\r");
        c.send(b"!A7F\r!b40\r");
        c.read_until(b"!b40\r+\r");
        c.send(b"?A\r");
        // Full scale 40 A on channel 1, half of it on channel 2.
        assert_eq!(c.read_until(b"14\r"), b"?A\r28\r14\r");
        assert_eq!(
            emu.device().received.last().map(|r| r.verdict),
            Some(Verdict::Query)
        );
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn the_watchdog_stops_the_motors_after_a_silent_second_and_reports_w() {
        let (emu, mut c, dir) = spawn("ax-watchdog", StartMode::Rs232);
        c.send(b"!A7F\r!B20\r");
        c.read_until(b"!B20\r+\r");
        assert_eq!(emu.device().channels(), (127, 32));
        // Commands resent well within a second keep it running.
        for _ in 0..10 {
            std::thread::sleep(Duration::from_millis(100));
            c.send(b"!A7F\r");
            c.read_until(b"+\r");
        }
        assert_eq!(emu.device().watchdog_trips, 0);
        assert_eq!(emu.device().channels().0, 127);
        // Then silence: a W once a second has passed, and more after it.
        assert_eq!(c.read_until(b"W"), b"W");
        assert!(emu.device().watchdog_stopped());
        assert_eq!(emu.device().channels(), (0, 0));
        assert_eq!(emu.device().drive_command(), DriveCommand::STOP);
        assert_eq!(c.read_until(b"W"), b"W");
        assert_eq!(
            emu.device().watchdog_trips,
            1,
            "one trip, reported every second"
        );
        // A character re-arms it; the motors wait for a command.
        c.send(b"\r");
        c.read_until(b"\r");
        assert!(!emu.device().watchdog_stopped());
        assert_eq!(emu.device().channels(), (0, 0));
        assert_eq!(emu.device().watchdog_trips, 1);
        let _ = std::fs::remove_dir_all(dir);
    }
}
