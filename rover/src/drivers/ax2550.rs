//! The RoboteQ AX2550 motor controller on RS-232 (9600 7E1): speed on
//! channel 1, steering on channel 2 (mixed mode). On open the driver sends
//! ten carriage returns, which switch a controller in R/C or analog mode to
//! RS-232 mode (it answers `OK`) and are echoed by one already there.
//!
//! Every character sent is echoed; a command is acknowledged with `+`, or
//! `-` when it arrived damaged. A damaged, unacknowledged or wrongly echoed
//! command is sent once more; a second failure is a device fault. Queries
//! (`?E` volts, `?A` amps) are answered with two lines of two hex digits
//! and no `+`.
//!
//! Safety: the controller's RS-232 watchdog stops the motors after 1 s
//! without a character. The driver leaves it on and never sends any
//! configuration (`^`) or reset (`%`) command; instead it resends the
//! current command at 10 Hz even when unchanged, and commands zero on both
//! channels when it shuts down.

use super::device_thread::{Exchange, Turn};
use super::link_stats::{LinkStats, Refusal};
use super::serial::{io_error, read_some};
use crate::devices::{DeviceError, DeviceErrorKind, DriveCommand};
use std::io::{Read, Write};
use std::sync::Arc;
use std::time::{Duration, Instant};

const DEVICE: &str = "drive";

/// The current command goes out this often, changed or not (the watchdog
/// needs a character at least every second; the manual asks for 5 Hz or
/// more to keep the motors smooth).
pub const RESEND_EVERY: Duration = Duration::from_millis(100);
/// Battery volts and motor amps are asked for this often.
pub const QUERY_EVERY: Duration = Duration::from_secs(1);
const LOG_VALUES_EVERY: Duration = Duration::from_secs(30);

/// The two channel commands (without their `\r`) for a normalised drive
/// command: `!A`/`!a` channel 1 forward/reverse (speed), `!B`/`!b` channel
/// 2 (turn: `B` counter-clockwise, `b` clockwise), each with 00..7F.
pub fn channel_commands(cmd: DriveCommand) -> [String; 2] {
    fn channel(forward: char, reverse: char, v: f64) -> String {
        let v = if v.is_finite() {
            v.clamp(-1.0, 1.0)
        } else {
            0.0
        };
        let n = (v.abs() * 127.0).round() as u8;
        let letter = if v < 0.0 && n > 0 { reverse } else { forward };
        format!("!{letter}{n:02X}")
    }
    [channel('A', 'a', cmd.speed), channel('B', 'b', cmd.turn)]
}

/// How one attempt at a command or query ended.
enum Attempt<T> {
    Done(T),
    Refused(Refusal, String),
    Silent,
}

/// The protocol core, generic over its transport.
#[derive(Debug)]
pub struct Ax2550<T> {
    io: Option<T>,
    stats: Arc<LinkStats>,
    timeout: Duration,
    command: DriveCommand,
    sent: Option<([String; 2], Instant)>,
    last_query: Option<Instant>,
    last_values_log: Option<Instant>,
    /// Bytes read but not yet used.
    pending: Vec<u8>,
    buf: Vec<u8>,
    watchdog_stops: u64,
}

impl<T: Read + Write + Send + 'static> Ax2550<T> {
    /// A controller on `transport`, `timeout` per answer. Call
    /// `enter_rs232_mode` (the thread does, on attach) before commanding.
    pub fn new(transport: T, stats: Arc<LinkStats>, timeout: Duration) -> Self {
        Self {
            io: Some(transport),
            stats,
            timeout,
            command: DriveCommand::STOP,
            sent: None,
            last_query: None,
            last_values_log: None,
            pending: Vec::new(),
            buf: vec![0; 256],
            watchdog_stops: 0,
        }
    }

    fn io(&mut self) -> Result<&mut T, DeviceError> {
        self.io
            .as_mut()
            .ok_or_else(|| DeviceError::new(DEVICE, DeviceErrorKind::Io, "port closed"))
    }

    fn write(&mut self, text: &str) -> Result<(), DeviceError> {
        let pending = std::mem::take(&mut self.pending);
        self.drop_stray(&pending);
        self.io()?
            .write_all(text.as_bytes())
            .map_err(|e| io_error(DEVICE, "write", &e))
    }

    /// Throws away bytes nobody asked for. Line ends and the watchdog's
    /// `W` are the controller's own chatter; anything else is line noise,
    /// and a burst of it counts as one refused message so the link's error
    /// rate shows a noisy line even when every command still gets through.
    fn drop_stray(&mut self, bytes: &[u8]) {
        self.stats.discard(bytes.len());
        let noise: Vec<u8> = bytes
            .iter()
            .copied()
            .filter(|b| !matches!(b, b'\r' | b'\n' | b'W' | b'+'))
            .collect();
        if !noise.is_empty() {
            let reason = if noise.iter().any(|b| *b >= 0x80) {
                Refusal::NotAscii
            } else {
                Refusal::Unexpected
            };
            self.stats.refuse(
                reason,
                &format!("{} stray bytes between answers", noise.len()),
            );
        }
    }

    /// Reads whatever arrived into `pending`; false when nothing did.
    fn fill(&mut self) -> Result<bool, DeviceError> {
        let mut buf = std::mem::take(&mut self.buf);
        let result = read_some(self.io()?, &mut buf);
        let n = result.map_err(|e| io_error(DEVICE, "read", &e));
        if let Ok(n) = n {
            self.pending.extend_from_slice(&buf[..n]);
            // A flood must not grow without bound: keep the newest bytes.
            if self.pending.len() > 4096 {
                let excess = self.pending.len() - 4096;
                self.pending.drain(..excess);
                self.stats.discard(excess);
            }
        }
        self.buf = buf;
        n.map(|n| n > 0)
    }

    fn watchdog_stop(&mut self) {
        self.watchdog_stops += 1;
        self.stats
            .set_value("watchdog_stops", self.watchdog_stops as f64);
        tracing::warn!(target: "ax2550", stops = self.watchdog_stops, "the controller's watchdog stopped the motors (no character for 1 s)");
    }

    /// Sends the ten carriage returns and waits for `OK` (R/C or analog
    /// mode switching over) or echoed returns (already in RS-232 mode).
    pub fn enter_rs232_mode(&mut self) -> Result<(), DeviceError> {
        self.write(&"\r".repeat(10))?;
        let deadline = Instant::now() + (self.timeout * 4).max(Duration::from_secs(1));
        let mut echoed = false;
        let mut other = 0usize;
        while Instant::now() < deadline {
            self.fill()?;
            let text = String::from_utf8_lossy(&self.pending).to_string();
            if text.contains("OK") {
                self.pending.clear();
                tracing::info!(target: "ax2550", "controller switched to RS-232 mode (OK)");
                return Ok(());
            }
            for b in std::mem::take(&mut self.pending) {
                match b {
                    b'\r' | b'\n' => echoed = true,
                    b'W' => self.watchdog_stop(),
                    b'+' | b'-' => {}
                    b'O' => self.pending.push(b), // maybe the start of "OK"
                    _ => other += 1,
                }
            }
            if echoed && other == 0 && self.pending.is_empty() {
                // Give a following "OK" no chance to be taken for junk.
                tracing::info!(target: "ax2550", "controller is in RS-232 mode (carriage returns echoed)");
                return Ok(());
            }
        }
        self.stats.discard(other);
        Err(DeviceError::new(
            DEVICE,
            DeviceErrorKind::Timeout,
            if other > 0 {
                format!("no OK after the ten carriage returns ({other} other bytes: not an AX2550, or the wrong line settings?)")
            } else {
                "no answer to the ten carriage returns".to_string()
            },
        ))
    }

    /// Waits for the echo of `text` and its `+`/`-`. An acknowledgement
    /// that does not follow the echo belongs to something else (a late
    /// answer, line noise): it is skipped, and the wait goes on, so a burst
    /// of noise costs counters, not the command.
    fn await_ack(&mut self, text: &str) -> Result<Attempt<()>, DeviceError> {
        let deadline = Instant::now() + self.timeout;
        let mut seen: Vec<u8> = Vec::new();
        let mut stray: Option<(Refusal, String)> = None;
        loop {
            let mut i = 0;
            while i < self.pending.len() {
                let b = self.pending[i];
                i += 1;
                match b {
                    b'\r' | b'\n' => {}
                    b'W' if seen.is_empty() => self.watchdog_stop(),
                    b'+' | b'-' if seen.ends_with(text.as_bytes()) => {
                        self.pending.drain(..i);
                        // Noise skipped on the way counts even though the
                        // command got through (a random burst whose last
                        // '+' fell just before the echo left no stray
                        // bytes, and the noise showed in no counter).
                        if let Some((reason, detail)) = stray.take() {
                            self.stats.refuse(reason, &detail);
                        }
                        let stray = seen[..seen.len() - text.len()].to_vec();
                        self.drop_stray(&stray);
                        return Ok(if b == b'+' {
                            Attempt::Done(())
                        } else {
                            Attempt::Refused(
                                Refusal::Nak,
                                format!("'-' for {text}: received with errors"),
                            )
                        });
                    }
                    b'+' | b'-' => {
                        if !seen.is_empty() {
                            let reason = if seen.iter().any(|b| *b >= 0x80) {
                                Refusal::NotAscii
                            } else {
                                Refusal::Echo
                            };
                            let detail =
                                format!("echo {:?} for {text}", String::from_utf8_lossy(&seen));
                            stray = Some((reason, detail));
                        }
                        self.stats.discard(seen.len() + 1);
                        seen.clear();
                    }
                    _ => {
                        if seen.len() >= 64 {
                            seen.remove(0);
                            self.stats.discard(1);
                        }
                        seen.push(b);
                    }
                }
            }
            self.pending.clear();
            if Instant::now() >= deadline {
                self.stats.discard(seen.len());
                return Ok(match stray {
                    Some((reason, detail)) => Attempt::Refused(reason, detail),
                    None => Attempt::Silent,
                });
            }
            self.fill()?;
        }
    }

    /// Waits for the echo of query `q` and its two hex values.
    fn await_values(&mut self, q: &str) -> Result<Attempt<[u8; 2]>, DeviceError> {
        let deadline = Instant::now() + self.timeout;
        loop {
            let text: Vec<u8> = self
                .pending
                .iter()
                .copied()
                .filter(|b| *b != b'W')
                .collect();
            let lines: Vec<&[u8]> = text.split(|b| *b == b'\r' || *b == b'\n').collect();
            // The last piece may still be arriving; whole lines only.
            let whole = &lines[..lines.len().saturating_sub(1)];
            let whole: Vec<&[u8]> = whole.iter().copied().filter(|l| !l.is_empty()).collect();
            if let Some(echo) = whole.iter().rposition(|l| l.ends_with(q.as_bytes())) {
                let after = &whole[echo + 1..];
                if let Some(bad) = after.iter().take(2).find(|l| !is_hex_byte(l)) {
                    let detail = format!(
                        "{:?} after {q} is not two hex digits",
                        String::from_utf8_lossy(bad)
                    );
                    self.pending.clear();
                    return Ok(Attempt::Refused(
                        if *bad == b"-" {
                            Refusal::Nak
                        } else if bad.iter().any(|b| *b >= 0x80) {
                            Refusal::NotAscii
                        } else {
                            Refusal::Malformed
                        },
                        detail,
                    ));
                }
                if after.len() >= 2 {
                    let v = [hex_byte(after[0]), hex_byte(after[1])];
                    self.pending.clear();
                    return Ok(Attempt::Done(v));
                }
            }
            if Instant::now() >= deadline {
                self.stats.discard(self.pending.len());
                self.pending.clear();
                return Ok(Attempt::Silent);
            }
            self.fill()?;
        }
    }

    /// Sends one command, once more on failure; a second failure is the
    /// device's fault.
    fn command_channel(&mut self, text: &str) -> Result<(), DeviceError> {
        let mut last: Attempt<()> = Attempt::Silent;
        for _ in 0..2 {
            self.write(&format!("{text}\r"))?;
            match self.await_ack(text)? {
                Attempt::Done(()) => {
                    self.stats.good();
                    return Ok(());
                }
                Attempt::Refused(reason, detail) => {
                    self.stats.refuse(reason, &detail);
                    last = Attempt::Refused(reason, detail);
                }
                Attempt::Silent => {
                    self.stats.refuse(
                        Refusal::Unexpected,
                        &format!("no acknowledgement for {text}"),
                    );
                    last = Attempt::Silent;
                }
            }
        }
        Err(self.failure(text, last))
    }

    fn query(&mut self, q: &str) -> Result<[u8; 2], DeviceError> {
        let mut last: Attempt<[u8; 2]> = Attempt::Silent;
        for _ in 0..2 {
            self.write(&format!("{q}\r"))?;
            match self.await_values(q)? {
                Attempt::Done(v) => {
                    self.stats.good();
                    return Ok(v);
                }
                Attempt::Refused(reason, detail) => {
                    self.stats.refuse(reason, &detail);
                    last = Attempt::Refused(reason, detail);
                }
                Attempt::Silent => {
                    self.stats
                        .refuse(Refusal::Unexpected, &format!("no answer to {q}"));
                    last = Attempt::Silent;
                }
            }
        }
        Err(self.failure(q, last))
    }

    fn failure<V>(&self, text: &str, last: Attempt<V>) -> DeviceError {
        let ms = self.timeout.as_millis();
        match last {
            Attempt::Silent | Attempt::Done(_) => DeviceError::new(
                DEVICE,
                DeviceErrorKind::Timeout,
                format!("no answer to {text} within {ms} ms, twice"),
            ),
            Attempt::Refused(Refusal::Nak, _) => DeviceError::new(
                DEVICE,
                DeviceErrorKind::Fault,
                format!("the controller refused {text} twice ('-')"),
            ),
            Attempt::Refused(reason, detail) => DeviceError::new(
                DEVICE,
                DeviceErrorKind::Protocol,
                format!("bad answer to {text} twice ({reason}: {detail})"),
            ),
        }
    }

    /// Battery volts and motor amps into the link values.
    fn read_values(&mut self, now: Instant) -> Result<(), DeviceError> {
        let [main, internal] = self.query("?E")?;
        let [amps_1, amps_2] = self.query("?A")?;
        let battery_v = 55.0 * f64::from(main) / 256.0;
        let internal_v = 28.5 * f64::from(internal) / 256.0;
        self.stats.set_value("battery_v", battery_v);
        self.stats.set_value("internal_v", internal_v);
        self.stats.set_value("amps_1", f64::from(amps_1));
        self.stats.set_value("amps_2", f64::from(amps_2));
        if self
            .last_values_log
            .is_none_or(|t| now.saturating_duration_since(t) >= LOG_VALUES_EVERY)
        {
            self.last_values_log = Some(now);
            tracing::info!(target: "ax2550", battery_v, internal_v, amps_1, amps_2, "battery and motor currents");
        }
        Ok(())
    }

    /// The current command (what the next resend sends).
    pub fn current(&self) -> DriveCommand {
        self.command
    }
}

fn is_hex_byte(l: &[u8]) -> bool {
    l.len() == 2 && l.iter().all(|b| b.is_ascii_hexdigit())
}

fn hex_byte(l: &[u8]) -> u8 {
    std::str::from_utf8(l)
        .ok()
        .and_then(|s| u8::from_str_radix(s, 16).ok())
        .unwrap_or(0)
}

impl<T: Read + Write + Send + 'static> Exchange for Ax2550<T> {
    type Transport = T;
    type Command = DriveCommand;
    type Reading = ();

    fn attach(&mut self, transport: T, _now: Instant) {
        self.io = Some(transport);
        self.pending.clear();
        self.sent = None;
        self.last_query = None;
    }

    fn start(&mut self, _now: Instant) -> Result<(), DeviceError> {
        self.enter_rs232_mode()
    }

    fn detach(&mut self) {
        self.io = None;
    }

    fn turn(&mut self, cmd: Option<DriveCommand>, now: Instant) -> Result<Turn<()>, DeviceError> {
        if let Some(c) = cmd {
            self.command = c;
        }
        let wanted = channel_commands(self.command);
        let due = match &self.sent {
            None => true,
            Some((last, at)) => {
                *last != wanted || now.saturating_duration_since(*at) >= RESEND_EVERY
            }
        };
        let mut answered = false;
        if due {
            for c in &wanted {
                self.command_channel(c)?;
            }
            self.sent = Some((wanted, now));
            answered = true;
        }
        if self
            .last_query
            .is_none_or(|t| now.saturating_duration_since(t) >= QUERY_EVERY)
        {
            self.read_values(now)?;
            self.last_query = Some(now);
            answered = true;
        }
        Ok(if answered {
            Turn::Answered
        } else {
            Turn::Quiet
        })
    }

    fn idle(&self, now: Instant) -> Duration {
        let resend = self.sent.as_ref().map_or(Duration::ZERO, |(_, at)| {
            (*at + RESEND_EVERY).saturating_duration_since(now)
        });
        let query = self.last_query.map_or(Duration::ZERO, |t| {
            (t + QUERY_EVERY).saturating_duration_since(now)
        });
        resend.min(query)
    }

    fn shutdown(&mut self) {
        self.command = DriveCommand::STOP;
        for c in channel_commands(DriveCommand::STOP) {
            if let Err(e) = self.command_channel(&c) {
                tracing::warn!(target: "ax2550", error = %e, "could not command zero on shutdown (the watchdog stops the motors within 1 s)");
                return;
            }
        }
        tracing::info!(target: "ax2550", "commanded zero on both channels");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drivers::test_transport::{as_7e1_read_as_8n1, ScriptCtl, Scripted};
    use rand::{Rng, SeedableRng};
    use std::sync::Mutex;

    /// How the fake controller misbehaves, per command it receives.
    #[derive(Debug, Clone, Copy, PartialEq)]
    enum Mood {
        Fine,
        Nak,
        Silent,
        BadEcho,
        Garbage,
    }

    /// A controller double in RS-232 mode: echoes every character, `+` for
    /// a well-formed command, `-` for a bad one, values for queries.
    fn controller(moods: Arc<Mutex<Vec<Mood>>>) -> impl FnMut(&[u8]) -> Vec<u8> + Send {
        let mut line = Vec::new();
        move |bytes: &[u8]| {
            let mut out = Vec::new();
            for &b in bytes {
                line.push(b);
                if b != b'\r' {
                    continue;
                }
                let cmd = String::from_utf8_lossy(&line[..line.len() - 1]).to_string();
                line.clear();
                if cmd.is_empty() {
                    out.push(b'\r');
                    continue;
                }
                let mood = {
                    let mut m = moods.lock().unwrap();
                    if m.is_empty() {
                        Mood::Fine
                    } else {
                        m.remove(0)
                    }
                };
                let mut echo = format!("{cmd}\r").into_bytes();
                match mood {
                    Mood::Silent => continue,
                    Mood::BadEcho => echo[1] = b'?',
                    Mood::Garbage => {
                        out.extend(as_7e1_read_as_8n1(&echo));
                        out.extend(b"+\r");
                        continue;
                    }
                    _ => {}
                }
                out.extend(echo);
                let well_formed = cmd.len() == 4
                    && matches!(&cmd[..2], "!A" | "!a" | "!B" | "!b")
                    && u8::from_str_radix(&cmd[2..], 16).is_ok_and(|v| v <= 0x7F);
                match (mood, cmd.as_str()) {
                    (Mood::Nak, _) => out.extend(b"-\r"),
                    (_, "?E") => out.extend(b"B2\rD6\r"),
                    (_, "?A") => out.extend(b"0C\r0A\r"),
                    _ if well_formed => out.extend(b"+\r"),
                    _ => out.extend(b"-\r"),
                }
            }
            out
        }
    }

    fn drive(moods: &[Mood]) -> (Ax2550<Scripted>, ScriptCtl, Arc<Mutex<Vec<Mood>>>) {
        let moods = Arc::new(Mutex::new(moods.to_vec()));
        let (t, ctl) = Scripted::new(controller(Arc::clone(&moods)));
        let d = Ax2550::new(t, Arc::new(LinkStats::new()), Duration::from_millis(30));
        (d, ctl, moods)
    }

    fn sent_commands(ctl: &ScriptCtl) -> Vec<String> {
        String::from_utf8_lossy(&ctl.written())
            .split('\r')
            .filter(|s| !s.is_empty())
            .map(String::from)
            .collect()
    }

    #[test]
    fn drive_commands_map_to_both_channels() {
        let c = |speed, turn| channel_commands(DriveCommand { speed, turn });
        assert_eq!(c(0.0, 0.0), ["!A00", "!B00"]);
        assert_eq!(c(1.0, -1.0), ["!A7F", "!b7F"]);
        assert_eq!(c(-0.5, 0.25), ["!a40", "!B20"]);
        assert_eq!(c(7.0, f64::NAN), ["!A7F", "!B00"], "clamped, NaN is zero");
        assert_eq!(c(-0.001, 0.0), ["!A00", "!B00"], "no reverse zero");
    }

    #[test]
    fn entering_rs232_mode_takes_ok_or_echoed_returns() {
        let (mut d, ctl, _) = drive(&[]);
        d.enter_rs232_mode().unwrap();
        assert_eq!(ctl.written(), b"\r\r\r\r\r\r\r\r\r\r");

        // A controller in R/C mode: data logging, then OK.
        let (t, _) = Scripted::new(|b: &[u8]| {
            if b.starts_with(b"\r\r") {
                b":00FE0011\r\nOK\r\n".to_vec()
            } else {
                Vec::new()
            }
        });
        let mut d = Ax2550::new(t, Arc::new(LinkStats::new()), Duration::from_millis(30));
        d.enter_rs232_mode().unwrap();

        // Something else on the line, or nothing at all: a timeout.
        let (t, _) = Scripted::new(|_: &[u8]| b"$GPGGA,1*00\r\n".to_vec());
        let mut d = Ax2550::new(t, Arc::new(LinkStats::new()), Duration::from_millis(10));
        let e = d.enter_rs232_mode().unwrap_err();
        assert!(e.message.contains("other bytes"), "{e}");
        let (t, _) = Scripted::new(|_: &[u8]| Vec::new());
        let mut d = Ax2550::new(t, Arc::new(LinkStats::new()), Duration::from_millis(10));
        assert_eq!(
            d.enter_rs232_mode().unwrap_err().kind(),
            DeviceErrorKind::Timeout
        );
    }

    #[test]
    fn the_command_is_resent_at_10_hz_even_unchanged_and_values_read_each_second() {
        let (mut d, ctl, _) = drive(&[]);
        let t0 = Instant::now();
        let cmd = DriveCommand {
            speed: 0.5,
            turn: -0.25,
        };
        assert_eq!(d.turn(Some(cmd), t0).unwrap(), Turn::Answered);
        assert_eq!(sent_commands(&ctl), ["!A40", "!b20", "?E", "?A"]);
        let snap = d.stats.snapshot();
        assert!((snap.values["battery_v"] - 55.0 * 178.0 / 256.0).abs() < 1e-9);
        assert!((snap.values["internal_v"] - 28.5 * 214.0 / 256.0).abs() < 1e-9);
        assert_eq!((snap.values["amps_1"], snap.values["amps_2"]), (12.0, 10.0));

        // Within the period nothing goes out unless the command changes.
        ctl.clear_written();
        assert_eq!(
            d.turn(None, t0 + Duration::from_millis(50)).unwrap(),
            Turn::Quiet
        );
        assert!(ctl.written().is_empty());
        assert_eq!(
            d.idle(t0 + Duration::from_millis(50)),
            Duration::from_millis(50)
        );
        d.turn(None, t0 + Duration::from_millis(100)).unwrap();
        assert_eq!(sent_commands(&ctl), ["!A40", "!b20"], "resent unchanged");
        ctl.clear_written();
        d.turn(Some(DriveCommand::STOP), t0 + Duration::from_millis(120))
            .unwrap();
        assert_eq!(
            sent_commands(&ctl),
            ["!A00", "!B00"],
            "a change goes out at once"
        );
        ctl.clear_written();
        d.turn(None, t0 + Duration::from_millis(1000)).unwrap();
        assert_eq!(sent_commands(&ctl), ["!A00", "!B00", "?E", "?A"]);
        assert!(
            !String::from_utf8_lossy(&ctl.written()).contains(['^', '%']),
            "never a parameter or reset command"
        );
    }

    #[test]
    fn one_retry_then_a_fault() {
        // One '-' or one silence: the resend succeeds.
        for mood in [Mood::Nak, Mood::Silent, Mood::BadEcho, Mood::Garbage] {
            let (mut d, ctl, _) = drive(&[mood]);
            d.turn(Some(DriveCommand::STOP), Instant::now()).unwrap();
            assert_eq!(
                sent_commands(&ctl)[..3],
                ["!A00", "!A00", "!B00"],
                "{mood:?}"
            );
            assert_eq!(d.stats.refused_total(), 1, "{mood:?}");
        }
        let expect = [
            (Mood::Nak, DeviceErrorKind::Fault),
            (Mood::Silent, DeviceErrorKind::Timeout),
            (Mood::BadEcho, DeviceErrorKind::Protocol),
        ];
        for (mood, kind) in expect {
            let (mut d, _, _) = drive(&[mood, mood]);
            let e = d
                .turn(Some(DriveCommand::STOP), Instant::now())
                .unwrap_err();
            assert_eq!(e.kind(), kind, "{mood:?}: {e}");
            assert!(e.message.contains("!A00"), "{e}");
        }
    }

    #[test]
    fn shutdown_commands_zero_on_both_channels() {
        let (mut d, ctl, _) = drive(&[]);
        let t0 = Instant::now();
        d.turn(
            Some(DriveCommand {
                speed: 1.0,
                turn: 1.0,
            }),
            t0,
        )
        .unwrap();
        ctl.clear_written();
        d.shutdown();
        assert_eq!(sent_commands(&ctl), ["!A00", "!B00"]);
    }

    #[test]
    fn watchdog_stops_are_counted_and_do_not_break_the_exchange() {
        let (t, _) = Scripted::new({
            let mut inner = controller(Arc::new(Mutex::new(Vec::new())));
            move |b: &[u8]| {
                let mut out = b"W".to_vec();
                out.extend(inner(b));
                out
            }
        });
        let mut d = Ax2550::new(t, Arc::new(LinkStats::new()), Duration::from_millis(30));
        d.turn(Some(DriveCommand::STOP), Instant::now()).unwrap();
        assert!(d.stats.snapshot().values["watchdog_stops"] >= 2.0);
        assert_eq!(d.stats.refused_total(), 0);
    }

    #[test]
    fn random_bytes_raise_counters_and_the_next_command_goes_through() {
        let seed: u64 = rand::rng().random();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (mut d, ctl, _) = drive(&[]);
        let t0 = Instant::now();
        d.turn(Some(DriveCommand::STOP), t0).unwrap();
        let good_before = d.stats.good_count();
        // Noise arrives unasked; the next exchange must still succeed (its
        // one retry covers an acknowledgement hidden in the noise).
        let noise: Vec<u8> = (0..2000).map(|_| rng.random()).collect();
        ctl.feed(&noise);
        d.turn(
            Some(DriveCommand {
                speed: 0.2,
                turn: 0.0,
            }),
            t0 + Duration::from_millis(10),
        )
        .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert!(d.stats.good_count() >= good_before + 2, "seed {seed}");
        let snap = d.stats.snapshot();
        assert!(snap.bytes_discarded > 0, "seed {seed}");
        // The noise shows in the error rate, not only in a byte count.
        assert!(
            snap.refused > 0 && snap.error_rate > 0.0,
            "seed {seed}: {snap:?}"
        );
    }
}
