//! The Devantech CMPS03 compass behind its BS2pe bridge board (thesis
//! Table 1-2). The board's firmware is ours, so is its protocol
//! (docs/devices.md): the driver asks `C\r\n` ten times a second, the board
//! answers `$CMP,bbbb*hh` (tenths of a degree, 0000 to 3599, clockwise from
//! magnetic north, NMEA-style checksum) or `$ERR,<code>*hh`. No reply
//! within the timeout (200 ms), or a refused one, and the driver asks once
//! more; a second failure fails the device.

use super::device_thread::{Exchange, Turn};
use super::line_port::LinePort;
use super::line_reader::LineReader;
use super::link_stats::{LinkStats, Refusal};
use super::nmea;
use crate::devices::{CompassReading, DeviceError, DeviceErrorKind};
use std::io::{Read, Write};
use std::sync::Arc;
use std::time::{Duration, Instant};

const DEVICE: &str = "compass";
/// The board's request line.
pub const REQUEST: &[u8] = b"C\r\n";
/// How often the bearing is asked for.
pub const POLL_EVERY: Duration = Duration::from_millis(100);
/// Replies are short; anything longer is line noise.
const MAX_REPLY: usize = 24;

/// What one reply line said.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// Tenths of a degree, 0..=3599.
    Bearing(u16),
    /// The board's own error report (`I2C`: the compass does not answer).
    BoardError(String),
}

/// Parses one reply line (without its line end).
pub fn parse_reply(line: &str) -> Result<Reply, (Refusal, String)> {
    let body = nmea::verify(line).map_err(|e| (e.reason, e.message))?;
    let (tag, value) = body
        .split_once(',')
        .ok_or_else(|| (Refusal::Malformed, format!("{line:?} has no ','")))?;
    match tag {
        "CMP" => {
            if value.len() != 4 || !value.bytes().all(|b| b.is_ascii_digit()) {
                return Err((
                    Refusal::Malformed,
                    format!("bearing {value:?} is not four digits"),
                ));
            }
            let tenths: u16 = value
                .parse()
                .map_err(|_| (Refusal::Malformed, format!("bearing {value:?}")))?;
            if tenths > 3599 {
                return Err((
                    Refusal::OutOfRange,
                    format!("bearing {tenths} tenths is beyond 3599"),
                ));
            }
            Ok(Reply::Bearing(tenths))
        }
        "ERR" if !value.is_empty() => Ok(Reply::BoardError(value.to_string())),
        _ => Err((
            Refusal::Unexpected,
            format!("{line:?} is not a compass reply"),
        )),
    }
}

enum Attempt {
    Bearing(u16),
    Refused(Refusal, String),
    BoardError(String),
    Silent,
}

/// The protocol core, generic over its transport.
#[derive(Debug)]
pub struct Cmps03Board<T> {
    port: LinePort<T>,
    timeout: Duration,
    last_poll: Option<Instant>,
}

impl<T: Read + Write + Send + 'static> Cmps03Board<T> {
    pub fn new(transport: T, stats: Arc<LinkStats>, timeout: Duration) -> Self {
        Self {
            port: LinePort::new(
                DEVICE,
                "reply",
                transport,
                LineReader::with_start(MAX_REPLY, b'$'),
                stats,
            ),
            timeout,
            last_poll: None,
        }
    }

    /// One request and the wait for its reply.
    fn attempt(&mut self) -> Result<Attempt, DeviceError> {
        // A half-received line from before belongs to an older request.
        self.port.forget_partial();
        self.port.write_all(REQUEST)?;
        let deadline = Instant::now() + self.timeout;
        let mut last_refusal: Option<(Refusal, String)> = None;
        loop {
            // A refused line is counted and the wait goes on: noise before
            // the reply must not cost the reply. A bearing or the board's
            // error report ends the attempt.
            for line in self.port.read_lines()? {
                let refusal = match line {
                    Err(counted) => counted,
                    Ok(text) => match parse_reply(&text) {
                        Ok(Reply::Bearing(b)) => return Ok(Attempt::Bearing(b)),
                        Ok(Reply::BoardError(code)) => return Ok(Attempt::BoardError(code)),
                        Err((reason, detail)) => {
                            self.port.stats().refuse(reason, &detail);
                            (reason, detail)
                        }
                    },
                };
                last_refusal = Some(refusal);
            }
            if Instant::now() >= deadline {
                return Ok(match last_refusal {
                    Some((reason, detail)) => Attempt::Refused(reason, detail),
                    None => Attempt::Silent,
                });
            }
        }
    }

    /// Asks for the bearing, once more on failure.
    pub fn read_bearing(&mut self) -> Result<CompassReading, DeviceError> {
        let mut last = Attempt::Silent;
        for _ in 0..2 {
            match self.attempt()? {
                Attempt::Bearing(tenths) => {
                    self.port.stats().good();
                    return Ok(CompassReading {
                        bearing_deg: f64::from(tenths) / 10.0,
                    });
                }
                Attempt::Refused(reason, detail) => {
                    // Counted as it arrived.
                    last = Attempt::Refused(reason, detail);
                }
                Attempt::BoardError(code) => {
                    self.port.stats().refuse(Refusal::DeviceError, &code);
                    last = Attempt::BoardError(code);
                }
                Attempt::Silent => last = Attempt::Silent,
            }
        }
        let ms = self.timeout.as_millis();
        Err(match last {
            Attempt::Silent | Attempt::Bearing(_) => DeviceError::new(
                DEVICE,
                DeviceErrorKind::Timeout,
                format!("no reply to C within {ms} ms, twice"),
            ),
            Attempt::BoardError(code) => DeviceError::new(
                DEVICE,
                DeviceErrorKind::Fault,
                if code == "I2C" {
                    "the board reports I2C: the CMPS03 does not answer on its bus".to_string()
                } else {
                    format!("the board reports error {code:?}")
                },
            ),
            Attempt::Refused(reason, detail) => DeviceError::new(
                DEVICE,
                DeviceErrorKind::Protocol,
                format!("bad reply twice ({reason}: {detail})"),
            ),
        })
    }
}

impl<T: Read + Write + Send + 'static> Exchange for Cmps03Board<T> {
    type Transport = T;
    type Command = ();
    type Reading = CompassReading;

    fn attach(&mut self, transport: T, _now: Instant) {
        self.port.attach(transport);
        self.last_poll = None;
    }

    fn detach(&mut self) {
        self.port.detach();
    }

    fn turn(&mut self, _: Option<()>, now: Instant) -> Result<Turn<CompassReading>, DeviceError> {
        if self
            .last_poll
            .is_some_and(|t| now.saturating_duration_since(t) < POLL_EVERY)
        {
            return Ok(Turn::Quiet);
        }
        self.last_poll = Some(now);
        let value = self.read_bearing()?;
        Ok(Turn::Reading { value, valid: true })
    }

    fn idle(&self, now: Instant) -> Duration {
        self.last_poll.map_or(Duration::ZERO, |t| {
            (t + POLL_EVERY).saturating_duration_since(now)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drivers::test_transport::{as_7e1_read_as_8n1, Scripted};
    use rand::{Rng, SeedableRng};
    use std::collections::VecDeque;
    use std::sync::Mutex;

    /// A board that answers each request with the next scripted reply.
    fn board(replies: &[&[u8]]) -> Cmps03Board<Scripted> {
        let replies = Arc::new(Mutex::new(
            replies.iter().map(|r| r.to_vec()).collect::<VecDeque<_>>(),
        ));
        let (t, _) = Scripted::new(move |b: &[u8]| {
            if b == REQUEST {
                replies.lock().unwrap().pop_front().unwrap_or_default()
            } else {
                Vec::new()
            }
        });
        Cmps03Board::new(t, Arc::new(LinkStats::new()), Duration::from_millis(20))
    }

    fn reply(bearing: &str) -> Vec<u8> {
        format!("{}\r\n", nmea::with_checksum(&format!("CMP,{bearing}"))).into_bytes()
    }

    #[test]
    fn bearings_come_in_tenths_of_a_degree() {
        assert_eq!(
            parse_reply(&nmea::with_checksum("CMP,0000")),
            Ok(Reply::Bearing(0))
        );
        assert_eq!(
            parse_reply(&nmea::with_checksum("CMP,3599")),
            Ok(Reply::Bearing(3599))
        );
        assert_eq!(
            parse_reply(&nmea::with_checksum("ERR,I2C")),
            Ok(Reply::BoardError("I2C".into()))
        );
        let mut b = board(&[&reply("1234")]);
        let r = b.read_bearing().unwrap();
        assert!((r.bearing_deg - 123.4).abs() < 1e-12);
    }

    #[test]
    fn bad_replies_are_refused_by_reason() {
        let cases = [
            (nmea::with_checksum("CMP,3600"), Refusal::OutOfRange),
            (nmea::with_checksum("CMP,12"), Refusal::Malformed),
            (nmea::with_checksum("CMP,-123"), Refusal::Malformed),
            (nmea::with_checksum("CMP,12a4"), Refusal::Malformed),
            (nmea::with_checksum("XYZ,1234"), Refusal::Unexpected),
            ("$CMP,1234*00".to_string(), Refusal::Checksum),
            ("$CMP,1234".to_string(), Refusal::NoChecksum),
        ];
        for (line, reason) in cases {
            assert_eq!(parse_reply(&line).unwrap_err().0, reason, "{line}");
        }
    }

    #[test]
    fn one_bad_or_missing_reply_is_asked_again() {
        let noise = as_7e1_read_as_8n1(&reply("0450"));
        for first in [
            reply("3600"),
            b"".to_vec(),
            noise,
            b"$CMP,0450*00\r\n".to_vec(),
        ] {
            let mut b = board(&[&first, &reply("0450")]);
            let r = b.read_bearing().unwrap();
            assert_eq!(r.bearing_deg, 45.0, "{first:?}");
        }
    }

    #[test]
    fn two_failures_fail_the_device_with_the_reason() {
        let err = nmea::with_checksum("ERR,I2C") + "\r\n";
        let cases: [(&[u8], DeviceErrorKind, &str); 3] = [
            (b"", DeviceErrorKind::Timeout, "no reply"),
            (err.as_bytes(), DeviceErrorKind::Fault, "I2C"),
            (b"$CMP,9999*00\r\n", DeviceErrorKind::Protocol, "checksum"),
        ];
        for (r, kind, word) in cases {
            let mut b = board(&[r, r]);
            let e = b.read_bearing().unwrap_err();
            assert_eq!(e.kind(), kind, "{e}");
            assert!(e.message.contains(word), "{e}");
        }
    }

    #[test]
    fn polls_ten_times_a_second() {
        let mut b = board(&[&reply("0010"), &reply("0020")]);
        let t0 = Instant::now();
        assert!(matches!(b.turn(None, t0).unwrap(), Turn::Reading { .. }));
        assert_eq!(
            b.turn(None, t0 + Duration::from_millis(50)).unwrap(),
            Turn::Quiet
        );
        assert_eq!(
            b.idle(t0 + Duration::from_millis(50)),
            Duration::from_millis(50)
        );
        let Turn::Reading { value, .. } = b.turn(None, t0 + Duration::from_millis(100)).unwrap()
        else {
            panic!("polled again")
        };
        assert_eq!(value.bearing_deg, 2.0);
    }

    #[test]
    fn random_bytes_and_floods_cost_counters_only() {
        let seed: u64 = rand::rng().random();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let noise: Vec<u8> = (0..3000).map(|_| rng.random()).collect();
        let mut flood = b"$CMP,".to_vec();
        flood.extend(vec![b'9'; 5000]);
        flood.extend(b"\r\n");
        // The noise and the flood come in place of a reply; the next
        // request is answered.
        for junk in [noise, flood] {
            let mut with_reply = junk.clone();
            with_reply.extend(b"\r\n");
            let mut b = board(&[&with_reply, &reply("1800")]);
            match b.read_bearing() {
                Ok(r) => assert_eq!(r.bearing_deg, 180.0, "seed {seed}"),
                Err(e) => panic!("seed {seed}: {e}"),
            }
            let snap = b.port.stats().snapshot();
            assert!(
                snap.refused + snap.bytes_discarded > 0,
                "seed {seed}: {snap:?}"
            );
            assert_eq!(snap.good, 1);
        }
    }
}
