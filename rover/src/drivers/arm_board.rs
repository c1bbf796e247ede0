//! The pickup arm behind its BS2pe bridge board (thesis 1.3.1): one ASCII
//! character per command, `1` up (answered `U`), `2` down (`D`), `3` status
//! (`UP`, `DOWN`, `MOVING` or `FAULT`). The driver sends a move when the
//! controller asks for a new one (and again if the board seems to have
//! forgotten it), asks the status five times a second, and treats no
//! answer within the timeout (500 ms) or a `FAULT` as the device's fault.

use super::device_thread::{Exchange, Turn};
use super::line_port::LinePort;
use super::line_reader::LineReader;
use super::link_stats::{LinkStats, Refusal};
use crate::devices::{ArmCommand, ArmPosition, DeviceError, DeviceErrorKind};
use std::io::{Read, Write};
use std::sync::Arc;
use std::time::{Duration, Instant};

const DEVICE: &str = "arm";
/// How often the status is asked for.
pub const STATUS_EVERY: Duration = Duration::from_millis(200);
/// A move the board reports neither done nor under way is sent again
/// after this long (the board may have been reset).
pub const REMIND_AFTER: Duration = Duration::from_secs(2);
const MAX_REPLY: usize = 16;

/// The byte that asks for a move, and the answer that confirms it.
pub fn move_request(cmd: ArmCommand) -> (u8, &'static str) {
    match cmd {
        ArmCommand::Up => (b'1', "U"),
        ArmCommand::Down => (b'2', "D"),
    }
}

/// The status request.
pub const STATUS_REQUEST: u8 = b'3';

/// A status answer, if it is one.
pub fn parse_status(line: &str) -> Option<ArmPosition> {
    match line {
        "UP" => Some(ArmPosition::Up),
        "DOWN" => Some(ArmPosition::Down),
        "MOVING" => Some(ArmPosition::Moving),
        _ => None,
    }
}

fn at(cmd: ArmCommand) -> ArmPosition {
    match cmd {
        ArmCommand::Up => ArmPosition::Up,
        ArmCommand::Down => ArmPosition::Down,
    }
}

/// The protocol core, generic over its transport.
#[derive(Debug)]
pub struct ArmBoard<T> {
    port: LinePort<T>,
    timeout: Duration,
    target: Option<ArmCommand>,
    sent: Option<(ArmCommand, Instant)>,
    position: Option<ArmPosition>,
    last_status: Option<Instant>,
}

impl<T: Read + Write + Send + 'static> ArmBoard<T> {
    pub fn new(transport: T, stats: Arc<LinkStats>, timeout: Duration) -> Self {
        Self {
            port: LinePort::new(
                DEVICE,
                "answer",
                transport,
                LineReader::new(MAX_REPLY),
                stats,
            ),
            timeout,
            target: None,
            sent: None,
            position: None,
            last_status: None,
        }
    }

    /// Sends `request` and waits for an answer `accept` takes. Other lines
    /// are counted and skipped (a late answer, noise); `FAULT` and silence
    /// are faults.
    fn ask<R>(
        &mut self,
        request: u8,
        accept: impl Fn(&str) -> Option<R>,
    ) -> Result<R, DeviceError> {
        self.port.forget_partial();
        self.port.write_all(&[request])?;
        let deadline = Instant::now() + self.timeout;
        loop {
            let mut answer = None;
            let mut fault = false;
            // Refused lines were counted by the port; skip them.
            for text in self.port.read_lines()?.into_iter().flatten() {
                if text == "FAULT" {
                    fault = true;
                    break;
                }
                match accept(&text) {
                    Some(r) => {
                        answer = Some(r);
                        break;
                    }
                    None => self.port.stats().refuse(
                        Refusal::Unexpected,
                        &format!("{text:?} after '{}'", char::from(request)),
                    ),
                }
            }
            if fault {
                self.port.stats().refuse(Refusal::DeviceError, "FAULT");
                return Err(DeviceError::new(
                    DEVICE,
                    DeviceErrorKind::Fault,
                    "the board reports FAULT: a limit switch was not reached within 5 s",
                ));
            }
            if let Some(r) = answer {
                self.port.stats().good();
                return Ok(r);
            }
            if Instant::now() >= deadline {
                return Err(DeviceError::new(
                    DEVICE,
                    DeviceErrorKind::Timeout,
                    format!(
                        "no answer to '{}' within {} ms: the arm is faulty",
                        char::from(request),
                        self.timeout.as_millis()
                    ),
                ));
            }
        }
    }

    fn needs_move(&self, target: ArmCommand, now: Instant) -> bool {
        match self.sent {
            None => true,
            Some((sent, _)) if sent != target => true,
            Some((_, when)) => {
                now.saturating_duration_since(when) >= REMIND_AFTER
                    && !matches!(self.position, Some(p) if p == at(target) || p == ArmPosition::Moving)
            }
        }
    }
}

impl<T: Read + Write + Send + 'static> Exchange for ArmBoard<T> {
    type Transport = T;
    type Command = ArmCommand;
    type Reading = ArmPosition;

    fn attach(&mut self, transport: T, _now: Instant) {
        self.port.attach(transport);
        self.sent = None;
        self.last_status = None;
    }

    fn detach(&mut self) {
        self.port.detach();
    }

    fn turn(
        &mut self,
        cmd: Option<ArmCommand>,
        now: Instant,
    ) -> Result<Turn<ArmPosition>, DeviceError> {
        if let Some(c) = cmd {
            self.target = Some(c);
        }
        let mut turn = Turn::Quiet;
        if let Some(target) = self.target.filter(|t| self.needs_move(*t, now)) {
            let (request, confirm) = move_request(target);
            self.ask(request, |l| (l == confirm).then_some(()))?;
            tracing::info!(target: "arm_board", command = target.name(), "move started");
            self.sent = Some((target, now));
            turn = Turn::Answered;
        }
        if self
            .last_status
            .is_none_or(|t| now.saturating_duration_since(t) >= STATUS_EVERY)
        {
            self.last_status = Some(now);
            let position = self.ask(STATUS_REQUEST, parse_status)?;
            self.position = Some(position);
            turn = Turn::Reading {
                value: position,
                valid: true,
            };
        }
        Ok(turn)
    }

    fn idle(&self, now: Instant) -> Duration {
        self.last_status.map_or(Duration::ZERO, |t| {
            (t + STATUS_EVERY).saturating_duration_since(now)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drivers::test_transport::{as_7e1_read_as_8n1, ScriptCtl, Scripted};
    use rand::{Rng, SeedableRng};
    use std::sync::Mutex;

    /// A board whose arm moves when told and reports where it is.
    fn board(faulty: bool) -> (ArmBoard<Scripted>, ScriptCtl, Arc<Mutex<&'static str>>) {
        let state = Arc::new(Mutex::new("DOWN"));
        let s = Arc::clone(&state);
        let (t, ctl) = Scripted::new(move |b: &[u8]| {
            let mut out = Vec::new();
            for &c in b {
                let mut st = s.lock().unwrap();
                match c {
                    b'1' => {
                        *st = "UP";
                        out.extend(b"U\r\n");
                    }
                    b'2' => {
                        *st = "DOWN";
                        out.extend(b"D\r\n");
                    }
                    b'3' if faulty => out.extend(b"FAULT\r\n"),
                    b'3' => out.extend(format!("{st}\r\n").as_bytes()),
                    _ => {}
                }
            }
            out
        });
        (
            ArmBoard::new(t, Arc::new(LinkStats::new()), Duration::from_millis(20)),
            ctl,
            state,
        )
    }

    fn position(t: Turn<ArmPosition>) -> ArmPosition {
        match t {
            Turn::Reading { value, .. } => value,
            other => panic!("no status: {other:?}"),
        }
    }

    #[test]
    fn a_move_is_sent_once_and_the_status_polled() {
        let (mut a, ctl, _) = board(false);
        let t0 = Instant::now();
        assert_eq!(position(a.turn(None, t0).unwrap()), ArmPosition::Down);
        assert_eq!(ctl.written(), b"3");
        ctl.clear_written();
        // The controller repeats its command every tick; one '1' goes out.
        assert_eq!(
            position(
                a.turn(Some(ArmCommand::Up), t0 + Duration::from_millis(200))
                    .unwrap()
            ),
            ArmPosition::Up
        );
        for k in 1..5 {
            a.turn(
                Some(ArmCommand::Up),
                t0 + Duration::from_millis(200 + 100 * k),
            )
            .unwrap();
        }
        assert_eq!(ctl.written(), b"1333", "one move, a status every 200 ms");
        ctl.clear_written();
        a.turn(Some(ArmCommand::Down), t0 + Duration::from_millis(800))
            .unwrap();
        assert_eq!(ctl.written(), b"23");
    }

    #[test]
    fn a_forgotten_move_is_sent_again() {
        let (mut a, ctl, state) = board(false);
        let t0 = Instant::now();
        a.turn(Some(ArmCommand::Up), t0).unwrap();
        // The board restarts and the arm is down again.
        *state.lock().unwrap() = "DOWN";
        a.turn(None, t0 + Duration::from_millis(200)).unwrap();
        ctl.clear_written();
        a.turn(None, t0 + Duration::from_millis(2500)).unwrap();
        assert_eq!(ctl.written(), b"13");
    }

    #[test]
    fn fault_and_silence_are_faults() {
        let (mut a, _, _) = board(true);
        let e = a.turn(None, Instant::now()).unwrap_err();
        assert_eq!(e.kind(), DeviceErrorKind::Fault);
        let (t, _) = Scripted::new(|_: &[u8]| Vec::new());
        let mut a = ArmBoard::new(t, Arc::new(LinkStats::new()), Duration::from_millis(20));
        let e = a.turn(None, Instant::now()).unwrap_err();
        assert_eq!(e.kind(), DeviceErrorKind::Timeout);
        assert!(e.message.contains("'3'"), "{e}");
    }

    #[test]
    fn noise_before_the_answer_is_counted_and_skipped() {
        let seed: u64 = rand::rng().random();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (mut a, ctl, _) = board(false);
        let mut noise: Vec<u8> = (0..3000).map(|_| rng.random()).collect();
        noise.extend(b"\r\n");
        noise.extend(as_7e1_read_as_8n1(b"DOWN\r\n"));
        noise.extend(vec![b'X'; 500]);
        noise.extend(b"\r\nWHAT\r\n");
        ctl.feed(&noise);
        match a.turn(None, Instant::now()) {
            Ok(t) => assert_eq!(position(t), ArmPosition::Down, "seed {seed}"),
            Err(e) => panic!("seed {seed}: {e}"),
        }
        let snap = a.port.stats().snapshot();
        assert!(snap.refused >= 3, "seed {seed}: {snap:?}");
        assert!(snap.refused_by_reason.contains_key("too_long"));
        assert!(snap.refused_by_reason.contains_key("not_ascii"));
    }
}
