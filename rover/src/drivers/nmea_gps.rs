//! The rover's GPS receiver (a Garmin GPS18 by default) talking NMEA 0183:
//! GGA gives the fixes, RMC stands in when a receiver sends no GGA, and
//! Garmin's PGRME adds the estimated horizontal error (published as the
//! link value `hpe_m`). A GGA of quality 0 or an RMC with status V is an
//! invalid reading, never a position; so are estimated, manual and
//! simulator fixes (qualities 6 to 8). No valid sentence for the timeout
//! (3 s) means the receiver is silent or talking nonsense: a timeout.

use super::device_thread::{Exchange, Turn};
use super::line_port::{Line, LinePort};
use super::line_reader::LineReader;
use super::link_stats::LinkStats;
use super::nmea::{self, Gga, Rmc, Sentence};
use crate::devices::{DeviceError, DeviceErrorKind, GpsFix};
use crate::geo::LatLon;
use std::io::{Read, Write};
use std::sync::Arc;
use std::time::{Duration, Instant};

const DEVICE: &str = "gps";

/// A GGA this recent makes an RMC redundant (same receiver cycle).
const GGA_FRESH: Duration = Duration::from_secs(2);

/// The protocol core, generic over its transport.
#[derive(Debug)]
pub struct NmeaGps<T> {
    port: LinePort<T>,
    timeout: Duration,
    last_good: Instant,
    last_gga: Option<(Gga, Instant)>,
    last_position: Option<LatLon>,
    last_alt_m: Option<f64>,
}

impl<T: Read + Write + Send + 'static> NmeaGps<T> {
    /// A receiver on `transport`; silent for `timeout` means failed.
    pub fn new(transport: T, stats: Arc<LinkStats>, timeout: Duration) -> Self {
        Self {
            port: LinePort::new(
                DEVICE,
                "line",
                transport,
                LineReader::with_start(nmea::MAX_LINE_LEN, b'$'),
                stats,
            ),
            timeout,
            last_good: Instant::now(),
            last_gga: None,
            last_position: None,
            last_alt_m: None,
        }
    }

    /// Frames and decodes bytes as they came off the line; the newest
    /// reading wins.
    pub fn absorb(&mut self, bytes: &[u8], now: Instant) -> Turn<GpsFix> {
        let lines = self.port.push(bytes);
        self.decode(lines, now)
    }

    /// Decodes framed lines (refused ones were counted by the port).
    fn decode(&mut self, lines: Vec<Line>, now: Instant) -> Turn<GpsFix> {
        let mut turn = Turn::Quiet;
        for text in lines.into_iter().flatten() {
            if let Some(t) = self.sentence(&text, now) {
                turn = match (turn, t) {
                    (Turn::Reading { value, valid }, Turn::Answered) => {
                        Turn::Reading { value, valid }
                    }
                    (_, t) => t,
                };
            }
        }
        turn
    }

    fn sentence(&mut self, text: &str, now: Instant) -> Option<Turn<GpsFix>> {
        let sentence = match nmea::parse_sentence(text) {
            Ok(s) => s,
            Err(e) => {
                tracing::trace!(target: "nmea_gps", line = text, error = %e, "sentence refused");
                self.port.stats().refuse(e.reason, &e.message);
                return None;
            }
        };
        self.port.stats().good();
        self.last_good = now;
        Some(match sentence {
            Sentence::Gga(g) => self.gga(g, now),
            Sentence::Rmc(r) => self.rmc(r, now),
            Sentence::Pgrme(e) => {
                if let Some(h) = e.horizontal_m {
                    self.port.stats().set_value("hpe_m", h);
                }
                if let Some(v) = e.vertical_m {
                    self.port.stats().set_value("vpe_m", v);
                }
                Turn::Answered
            }
            Sentence::Other { .. } => {
                self.port.stats().ignore();
                Turn::Answered
            }
        })
    }

    fn gga(&mut self, g: Gga, now: Instant) -> Turn<GpsFix> {
        self.last_gga = Some((g, now));
        let valid = g.is_navigation_fix();
        if valid {
            self.last_position = g.position;
            if g.alt_m.is_some() {
                self.last_alt_m = g.alt_m;
            }
        }
        let fix = GpsFix {
            position: self.position_or_last(g.position.filter(|_| valid)),
            alt_m: g.alt_m.or(self.last_alt_m).unwrap_or(0.0),
            quality: g.quality,
            sats: g.sats.unwrap_or(0),
            hdop: g.hdop.unwrap_or(0.0),
        };
        self.port.stats().set_value("sats", f64::from(fix.sats));
        Turn::Reading { value: fix, valid }
    }

    fn rmc(&mut self, r: Rmc, now: Instant) -> Turn<GpsFix> {
        if self
            .last_gga
            .is_some_and(|(_, at)| now.saturating_duration_since(at) < GGA_FRESH)
        {
            // The receiver sends GGA: it has said all this already.
            return Turn::Answered;
        }
        let valid = r.is_navigation_fix();
        if valid {
            self.last_position = r.position;
        }
        Turn::Reading {
            value: GpsFix {
                position: self.position_or_last(r.position.filter(|_| valid)),
                alt_m: self.last_alt_m.unwrap_or(0.0),
                quality: if r.has_fix() { r.quality() } else { 0 },
                sats: 0,
                hdop: 0.0,
            },
            valid,
        }
    }

    /// An invalid reading still carries a position: the last good one (or
    /// 0,0 before any), which nobody navigates by.
    fn position_or_last(&self, p: Option<LatLon>) -> LatLon {
        p.or(self.last_position).unwrap_or(LatLon::new(0.0, 0.0))
    }
}

impl<T: Read + Write + Send + 'static> Exchange for NmeaGps<T> {
    type Transport = T;
    type Command = ();
    type Reading = GpsFix;

    fn attach(&mut self, transport: T, now: Instant) {
        self.port.attach(transport);
        self.last_good = now;
    }

    fn detach(&mut self) {
        self.port.detach();
    }

    fn turn(&mut self, _: Option<()>, now: Instant) -> Result<Turn<GpsFix>, DeviceError> {
        let lines = self.port.read_lines()?;
        let turn = self.decode(lines, now);
        if matches!(turn, Turn::Quiet)
            && now.saturating_duration_since(self.last_good) > self.timeout
        {
            return Err(DeviceError::new(
                DEVICE,
                DeviceErrorKind::Timeout,
                format!(
                    "no valid NMEA sentence for {:.1} s ({} refused so far)",
                    self.timeout.as_secs_f64(),
                    self.port.stats().refused_total()
                ),
            ));
        }
        Ok(turn)
    }

    fn idle(&self, _now: Instant) -> Duration {
        Duration::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drivers::nmea::with_checksum;
    use crate::drivers::test_transport::{as_7e1_read_as_8n1, Scripted};
    use rand::{Rng, SeedableRng};

    fn gps() -> (NmeaGps<Scripted>, crate::drivers::test_transport::ScriptCtl) {
        let (t, ctl) = Scripted::new(|_| Vec::new());
        (
            NmeaGps::new(t, Arc::new(LinkStats::new()), Duration::from_secs(3)),
            ctl,
        )
    }

    fn gga(quality: u8) -> String {
        with_checksum(&format!(
            "GPGGA,093802,3947.4394,N,11958.3730,W,{quality},08,0.9,1231.0,M,-22.0,M,,"
        )) + "\r\n"
    }

    fn reading(t: Turn<GpsFix>) -> (GpsFix, bool) {
        match t {
            Turn::Reading { value, valid } => (value, valid),
            other => panic!("no reading: {other:?}"),
        }
    }

    #[test]
    fn gga_fixes_become_valid_readings() {
        let (mut g, _) = gps();
        let (fix, valid) = reading(g.absorb(gga(1).as_bytes(), Instant::now()));
        assert!(valid);
        assert!((fix.position.lat - 39.790657).abs() < 1e-6, "{fix:?}");
        assert!((fix.position.lon + 119.972883).abs() < 1e-6, "{fix:?}");
        assert_eq!((fix.quality, fix.sats, fix.alt_m), (1, 8, 1231.0));
        assert_eq!(g.port.stats().good_count(), 1);
    }

    #[test]
    fn no_fix_and_simulated_fixes_are_invalid_readings() {
        let (mut g, _) = gps();
        let now = Instant::now();
        reading(g.absorb(gga(1).as_bytes(), now));
        for line in [
            with_checksum("GPGGA,093803,,,,,0,00,,,M,,M,,") + "\r\n",
            gga(8),
            gga(6),
        ] {
            let (fix, valid) = reading(g.absorb(line.as_bytes(), now));
            assert!(!valid, "{line}");
            assert!(
                (fix.position.lat - 39.790657).abs() < 1e-6,
                "the last good position, not the claimed one"
            );
        }
    }

    #[test]
    fn rmc_stands_in_only_without_gga() {
        let (mut g, _) = gps();
        let now = Instant::now();
        let rmc_a =
            with_checksum("GPRMC,093802,A,3947.4394,N,11958.3730,W,0.0,0.0,160305,,,A") + "\r\n";
        let rmc_v =
            with_checksum("GPRMC,093802,V,3947.4394,N,11958.3730,W,0.0,0.0,160305,,,N") + "\r\n";
        let (fix, valid) = reading(g.absorb(rmc_a.as_bytes(), now));
        assert!(valid && fix.quality == 1);
        assert!(!reading(g.absorb(rmc_v.as_bytes(), now)).1);
        reading(g.absorb(gga(2).as_bytes(), now));
        assert_eq!(g.absorb(rmc_a.as_bytes(), now), Turn::Answered);
        let later = now + Duration::from_secs(5);
        assert!(reading(g.absorb(rmc_a.as_bytes(), later)).1);
    }

    #[test]
    fn pgrme_is_published_and_other_sentences_keep_it_alive() {
        let (mut g, _) = gps();
        let t = g.absorb(
            b"$PGRME,1.7,M,2.4,M,3.0,M*2D\r\n$PGRMM,WGS 84*06\r\n",
            Instant::now(),
        );
        assert_eq!(t, Turn::Answered);
        let snap = g.port.stats().snapshot();
        assert_eq!(snap.values.get("hpe_m"), Some(&1.7));
        assert_eq!((snap.good, snap.ignored), (2, 1));
    }

    #[test]
    fn silence_beyond_the_timeout_is_a_timeout() {
        let (mut g, _) = gps();
        let start = Instant::now();
        g.attach(Scripted::new(|_| Vec::new()).0, start);
        assert_eq!(
            g.turn(None, start + Duration::from_secs(2)).unwrap(),
            Turn::Quiet
        );
        let e = g.turn(None, start + Duration::from_secs(4)).unwrap_err();
        assert_eq!(e.kind(), DeviceErrorKind::Timeout);
        // Bad sentences are no sign of life either.
        let (t, ctl) = Scripted::new(|_| Vec::new());
        g.attach(t, start);
        ctl.feed(gga(1).replace('W', "E").as_bytes());
        let e = g.turn(None, start + Duration::from_secs(4)).unwrap_err();
        assert!(e.message.contains("1 refused"), "{e}");
    }

    #[test]
    fn a_pulled_cable_is_an_io_error() {
        let (mut g, ctl) = gps();
        ctl.break_link();
        assert_eq!(
            g.turn(None, Instant::now()).unwrap_err().kind(),
            DeviceErrorKind::Io
        );
    }

    #[test]
    fn bad_input_raises_counters_and_the_next_good_fix_is_accepted() {
        let seed: u64 = rand::rng().random();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (mut g, _) = gps();
        let now = Instant::now();
        let good = gga(1);
        let mut bad: Vec<Vec<u8>> = vec![
            good.as_bytes()[..30].to_vec(),          // cut by the next '$'
            good.replace("*", "").into_bytes(),      // checksum missing
            good.replace("0.9", "0.8").into_bytes(), // checksum wrong
            format!("${}\r\n", "A".repeat(300)).into_bytes(), // flood
            as_7e1_read_as_8n1(good.as_bytes()),     // wrong parity
            (with_checksum("GPGGA,093802,9947.4394,N,11958.3730,W,1,08,0.9,1231.0,M,,M,,")
                + "\r\n")
                .into_bytes(), // out of range
        ];
        let noise: Vec<u8> = (0..5000).map(|_| rng.random()).collect();
        bad.push(noise);
        for chunk in &bad {
            let t = g.absorb(chunk, now);
            assert!(
                !matches!(t, Turn::Reading { valid: true, .. }),
                "seed {seed}: bad input made a fix: {chunk:?}"
            );
        }
        // Random bytes may hold a line end or a '$' anywhere: after them, a
        // line end closes whatever they left open.
        g.absorb(b"\r\n", now);
        let snap = g.port.stats().snapshot();
        assert!(snap.refused >= 6, "seed {seed}: {snap:?}");
        for reason in [
            "cut",
            "no_checksum",
            "checksum",
            "too_long",
            "not_ascii",
            "out_of_range",
        ] {
            assert!(
                snap.refused_by_reason.contains_key(reason),
                "seed {seed}: no {reason} in {snap:?}"
            );
        }
        assert!(snap.bytes_discarded > 0);
        let (fix, valid) = reading(g.absorb(good.as_bytes(), now));
        assert!(valid && fix.sats == 8, "seed {seed}");
    }
}
