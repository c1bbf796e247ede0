//! The CanSat's radio beacon through a MaxStream 9XStream modem in
//! transparent mode (9600 8N1): what the CanSat sends arrives as sent.
//! Two kinds of line are reports: an NMEA GGA forwarded from the CanSat's
//! GPS (checked as the rover's own GPS checks it), and our CSV telemetry
//! line `TEAM,HH:MM:SS,PACKET,LAT,LON,ALT`.
//!
//! Beacon data is untrusted (a radio link, another team's hardware): on top
//! of the format checks, a report is refused when its position or altitude
//! is impossible, when it implies a jump from the last accepted report
//! faster than 100 m/s across or 80 m/s up or down, or when its packet
//! count goes backwards. So that one bad report that slipped through cannot
//! lock the beacon out for good, three refused reports in a row that agree
//! with each other (by the same limits) are taken as the new track.

use super::device_thread::{Exchange, Turn};
use super::line_port::{Line, LinePort};
use super::line_reader::LineReader;
use super::link_stats::{LinkStats, Refusal};
use super::nmea::{self, Sentence};
use crate::devices::{BeaconReport, DeviceError, DeviceErrorKind};
use crate::geo::LatLon;
use std::io::{Read, Write};
use std::sync::Arc;
use std::time::{Duration, Instant};

const DEVICE: &str = "beacon";
/// Lines longer than this are refused (the line end not counted).
pub const MAX_LINE_LEN: usize = 120;
pub const MAX_HORIZONTAL_MPS: f64 = 100.0;
pub const MAX_VERTICAL_MPS: f64 = 80.0;
pub const MIN_ALT_M: f64 = -500.0;
pub const MAX_ALT_M: f64 = 12_000.0;
/// Consistent refused reports it takes to accept a new track.
pub const REANCHOR_AFTER: usize = 3;
/// Reports come at most about once a second; two closer than this (a
/// burst the radio held back) are judged as a second apart.
const MIN_DT_S: f64 = 1.0;

/// One report as it came off the line, before the plausibility checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawReport {
    pub position: LatLon,
    pub alt_m: f64,
    pub packet: Option<u32>,
    /// UTC seconds of the day, as the CanSat stamped it.
    pub time_s: Option<f64>,
}

/// Parses one CSV telemetry line.
pub fn parse_csv(line: &str) -> Result<RawReport, (Refusal, String)> {
    let malformed = |m: String| (Refusal::Malformed, m);
    let f: Vec<&str> = line.split(',').collect();
    if f.len() != 6 {
        return Err(malformed(format!(
            "{} fields; TEAM,HH:MM:SS,PACKET,LAT,LON,ALT has 6",
            f.len()
        )));
    }
    let team = f[0];
    if team.is_empty()
        || team.len() > 16
        || !team
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
    {
        return Err(malformed(format!(
            "team {team:?} is not 1 to 16 letters, digits, '_' or '-'"
        )));
    }
    let time = f[1];
    let (hms, frac) = time.split_once('.').unwrap_or((time, ""));
    let parts: Vec<&str> = hms.split(':').collect();
    if parts.len() != 3
        || parts
            .iter()
            .any(|p| p.len() != 2 || !p.bytes().all(|b| b.is_ascii_digit()))
        || !frac.bytes().all(|b| b.is_ascii_digit())
    {
        return Err(malformed(format!("time {time:?} is not HH:MM:SS")));
    }
    let digits = format!(
        "{}{}{}{}",
        parts[0],
        parts[1],
        parts[2],
        if frac.is_empty() {
            String::new()
        } else {
            format!(".{frac}")
        }
    );
    let tod = nmea::parse_time(&digits)
        .map_err(|e| (e.reason, format!("time {time:?}: {}", e.message)))?
        .ok_or_else(|| malformed(format!("time {time:?}")))?;
    let packet = f[2];
    if packet.is_empty() || !packet.bytes().all(|b| b.is_ascii_digit()) {
        return Err(malformed(format!(
            "packet count {packet:?} is not a whole number"
        )));
    }
    let packet: u32 = packet.parse().map_err(|_| {
        (
            Refusal::OutOfRange,
            format!("packet count {packet} is too large"),
        )
    })?;
    let number = |s: &str, what: &str| {
        nmea::parse_decimal(s).ok_or_else(|| malformed(format!("{what} {s:?} is not a number")))
    };
    let lat = number(f[3], "latitude")?;
    let lon = number(f[4], "longitude")?;
    let alt_m = number(f[5], "altitude")?;
    Ok(RawReport {
        position: LatLon::new(lat, lon),
        alt_m,
        packet: Some(packet),
        time_s: Some(tod.seconds_of_day()),
    })
}

/// Positions and altitudes no CanSat can report.
pub fn check_ranges(r: &RawReport) -> Result<(), (Refusal, String)> {
    let p = r.position;
    if !(p.lat.is_finite() && (-90.0..=90.0).contains(&p.lat)) {
        return Err((
            Refusal::OutOfRange,
            format!("latitude {} is outside ±90", p.lat),
        ));
    }
    if !(p.lon.is_finite() && (-180.0..=180.0).contains(&p.lon)) {
        return Err((
            Refusal::OutOfRange,
            format!("longitude {} is outside ±180", p.lon),
        ));
    }
    if !(r.alt_m.is_finite() && (MIN_ALT_M..=MAX_ALT_M).contains(&r.alt_m)) {
        return Err((
            Refusal::OutOfRange,
            format!(
                "altitude {} m is outside {MIN_ALT_M}..={MAX_ALT_M}",
                r.alt_m
            ),
        ));
    }
    Ok(())
}

/// Great-circle distance in metres (plenty accurate for a jump check).
pub fn distance_m(a: LatLon, b: LatLon) -> f64 {
    const R: f64 = 6_371_008.8;
    let (la1, la2) = (a.lat.to_radians(), b.lat.to_radians());
    let dla = la2 - la1;
    let dlo = (b.lon - a.lon).to_radians();
    let h = (dla / 2.0).sin().powi(2) + la1.cos() * la2.cos() * (dlo / 2.0).sin().powi(2);
    2.0 * R * h.sqrt().min(1.0).asin()
}

#[derive(Debug, Clone, Copy)]
struct Accepted {
    report: RawReport,
    at: Instant,
}

/// Whether `next` can follow `prev`; the reason when it cannot.
fn follows(prev: &Accepted, next: &Accepted) -> Result<(), String> {
    if let (Some(a), Some(b)) = (prev.report.packet, next.report.packet) {
        if b < a {
            return Err(format!("packet {b} after packet {a}"));
        }
    }
    let by_clock = next.at.saturating_duration_since(prev.at).as_secs_f64();
    let dt = match (prev.report.time_s, next.report.time_s) {
        (Some(a), Some(b)) => {
            // Across midnight, 23:59:59 to 00:00:01 is two seconds.
            let d = (b - a + 86_400.0 + 43_200.0).rem_euclid(86_400.0) - 43_200.0;
            if d > 0.0 {
                d
            } else {
                by_clock
            }
        }
        _ => by_clock,
    }
    .max(MIN_DT_S);
    let across = distance_m(prev.report.position, next.report.position) / dt;
    if across > MAX_HORIZONTAL_MPS {
        return Err(format!(
            "moved {:.0} m in {dt:.1} s ({across:.0} m/s, limit {MAX_HORIZONTAL_MPS})",
            distance_m(prev.report.position, next.report.position)
        ));
    }
    let up = (next.report.alt_m - prev.report.alt_m).abs() / dt;
    if up > MAX_VERTICAL_MPS {
        return Err(format!(
            "climbed or fell {:.0} m in {dt:.1} s ({up:.0} m/s, limit {MAX_VERTICAL_MPS})",
            (next.report.alt_m - prev.report.alt_m).abs()
        ));
    }
    Ok(())
}

/// The plausibility filter on its own, for tests and replays.
#[derive(Debug, Default)]
pub struct Plausibility {
    last: Option<Accepted>,
    /// Refused reports that agree with each other, oldest first.
    candidates: Vec<Accepted>,
}

impl Plausibility {
    /// Accepts or refuses `report`, received at `at`.
    pub fn check(&mut self, report: RawReport, at: Instant) -> Result<(), String> {
        let next = Accepted { report, at };
        let Some(last) = self.last else {
            self.last = Some(next);
            return Ok(());
        };
        let why = match follows(&last, &next) {
            Ok(()) => {
                self.last = Some(next);
                self.candidates.clear();
                return Ok(());
            }
            Err(why) => why,
        };
        match self.candidates.last() {
            Some(c) if follows(c, &next).is_ok() => self.candidates.push(next),
            _ => self.candidates = vec![next],
        }
        if self.candidates.len() >= REANCHOR_AFTER {
            tracing::warn!(target: "xstream_beacon", refused_in_a_row = REANCHOR_AFTER, "reports agree with each other but not with the old track: taking them as the new track");
            self.candidates.clear();
            self.last = Some(next);
            return Ok(());
        }
        Err(why)
    }
}

/// The protocol core, generic over its transport.
#[derive(Debug)]
pub struct XStreamBeacon<T> {
    port: LinePort<T>,
    timeout: Option<Duration>,
    last_good: Instant,
    plausibility: Plausibility,
}

impl<T: Read + Write + Send + 'static> XStreamBeacon<T> {
    /// `timeout`: none by default (the CanSat talks when it can).
    pub fn new(transport: T, stats: Arc<LinkStats>, timeout: Option<Duration>) -> Self {
        Self {
            port: LinePort::new(
                DEVICE,
                "line",
                transport,
                LineReader::restarting_on(MAX_LINE_LEN, b'$'),
                stats,
            ),
            timeout,
            last_good: Instant::now(),
            plausibility: Plausibility::default(),
        }
    }

    /// Frames and checks bytes as they came off the radio; the newest
    /// accepted report wins.
    pub fn absorb(&mut self, bytes: &[u8], now: Instant) -> Turn<BeaconReport> {
        let lines = self.port.push(bytes);
        self.decode(lines, now)
    }

    /// Checks framed lines (refused ones were counted by the port).
    fn decode(&mut self, lines: Vec<Line>, now: Instant) -> Turn<BeaconReport> {
        let mut turn = Turn::Quiet;
        for text in lines.into_iter().flatten() {
            match self.line(&text, now) {
                Ok(Some(report)) => {
                    turn = Turn::Reading {
                        value: report,
                        valid: true,
                    }
                }
                Ok(None) => {
                    if matches!(turn, Turn::Quiet) {
                        turn = Turn::Answered;
                    }
                }
                Err((reason, detail)) => {
                    tracing::debug!(target: "xstream_beacon", reason = %reason, detail = %detail, "beacon line refused");
                    self.port.stats().refuse(reason, &detail);
                }
            }
        }
        turn
    }

    /// One line: a report, nothing usable but well-formed, or a refusal.
    fn line(
        &mut self,
        text: &str,
        now: Instant,
    ) -> Result<Option<BeaconReport>, (Refusal, String)> {
        let raw = if text.starts_with('$') {
            match nmea::parse_sentence(text).map_err(|e| (e.reason, e.message))? {
                Sentence::Gga(g) if g.is_navigation_fix() => {
                    let alt_m = g
                        .alt_m
                        .ok_or((Refusal::Malformed, "GGA without an altitude".to_string()))?;
                    RawReport {
                        position: g.position.unwrap_or(LatLon::new(0.0, 0.0)),
                        alt_m,
                        packet: None,
                        time_s: g.time.map(|t| t.seconds_of_day()),
                    }
                }
                // A GGA without a fix, or another sentence: the link works,
                // there is no position in it.
                _ => {
                    self.port.stats().good();
                    self.port.stats().ignore();
                    self.last_good = now;
                    return Ok(None);
                }
            }
        } else {
            parse_csv(text)?
        };
        check_ranges(&raw)?;
        self.plausibility
            .check(raw, now)
            .map_err(|why| (Refusal::Implausible, why))?;
        self.port.stats().good();
        self.last_good = now;
        Ok(Some(BeaconReport {
            position: raw.position,
            alt_m: raw.alt_m,
            packet: raw.packet,
        }))
    }
}

impl<T: Read + Write + Send + 'static> Exchange for XStreamBeacon<T> {
    type Transport = T;
    type Command = ();
    type Reading = BeaconReport;

    fn attach(&mut self, transport: T, now: Instant) {
        self.port.attach(transport);
        self.last_good = now;
    }

    fn detach(&mut self) {
        self.port.detach();
    }

    fn turn(&mut self, _: Option<()>, now: Instant) -> Result<Turn<BeaconReport>, DeviceError> {
        let lines = self.port.read_lines()?;
        let turn = self.decode(lines, now);
        if let Some(limit) = self.timeout {
            if matches!(turn, Turn::Quiet) && now.saturating_duration_since(self.last_good) > limit
            {
                return Err(DeviceError::new(
                    DEVICE,
                    DeviceErrorKind::Timeout,
                    format!("nothing usable for {:.1} s", limit.as_secs_f64()),
                ));
            }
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

    fn beacon() -> XStreamBeacon<Scripted> {
        XStreamBeacon::new(
            Scripted::new(|_| Vec::new()).0,
            Arc::new(LinkStats::new()),
            None,
        )
    }

    fn csv(packet: u32, secs: u32, lat: f64, lon: f64, alt: f64) -> String {
        format!(
            "NEVADASAT,18:{:02}:{:02},{packet},{lat:.6},{lon:.6},{alt:.1}\r\n",
            secs / 60,
            secs % 60
        )
    }

    fn report(t: Turn<BeaconReport>) -> BeaconReport {
        match t {
            Turn::Reading { value, .. } => value,
            other => panic!("no report: {other:?}"),
        }
    }

    #[test]
    fn the_documented_csv_line_is_a_report() {
        let mut b = beacon();
        let r = report(b.absorb(
            b"NEVADASAT,18:04:31,412,39.790656,-119.972883,1261.4\r\n",
            Instant::now(),
        ));
        assert_eq!(r.position, LatLon::new(39.790656, -119.972883));
        assert_eq!((r.alt_m, r.packet), (1261.4, Some(412)));
    }

    #[test]
    fn forwarded_gga_is_a_report_and_a_no_fix_gga_is_not() {
        let mut b = beacon();
        let now = Instant::now();
        let gga = with_checksum("GPGGA,180431,3947.4394,N,11958.3730,W,1,07,1.1,1502.0,M,,M,,");
        let r = report(b.absorb(format!("{gga}\r\n").as_bytes(), now));
        assert!((r.position.lat - 39.790657).abs() < 1e-6 && r.packet.is_none());
        let none = with_checksum("GPGGA,180432,,,,,0,00,,,M,,M,,");
        assert_eq!(
            b.absorb(format!("{none}\r\n").as_bytes(), now),
            Turn::Answered
        );
    }

    #[test]
    fn bad_lines_are_refused_by_reason() {
        let cases: [(&str, Refusal); 10] = [
            (
                "NEVADASAT,18:04:31,412,91.0,-119.97,1261.4",
                Refusal::OutOfRange,
            ),
            (
                "NEVADASAT,18:04:31,412,39.79,-181.0,1261.4",
                Refusal::OutOfRange,
            ),
            (
                "NEVADASAT,18:04:31,412,39.79,-119.97,12001",
                Refusal::OutOfRange,
            ),
            (
                "NEVADASAT,18:04:31,412,39.79,-119.97,-501",
                Refusal::OutOfRange,
            ),
            ("NEVADASAT,18:04:31,412,39.79,-119.97", Refusal::Malformed),
            (
                "NEVADA SAT,18:04:31,412,39.79,-119.97,1261.4",
                Refusal::Malformed,
            ),
            (
                "NEVADASAT,18:4:31,412,39.79,-119.97,1261.4",
                Refusal::Malformed,
            ),
            (
                "NEVADASAT,25:04:31,412,39.79,-119.97,1261.4",
                Refusal::OutOfRange,
            ),
            (
                "NEVADASAT,18:04:31,-4,39.79,-119.97,1261.4",
                Refusal::Malformed,
            ),
            (
                "NEVADASAT,18:04:31,412,39.79,-119.97,NaN",
                Refusal::Malformed,
            ),
        ];
        let mut b = beacon();
        for (line, reason) in cases {
            let before = b.port.stats().refused_count(reason);
            let t = b.absorb(format!("{line}\r\n").as_bytes(), Instant::now());
            assert_eq!(t, Turn::Quiet, "{line}");
            assert_eq!(b.port.stats().refused_count(reason), before + 1, "{line}");
        }
        let long = format!("NEVADASAT,{}\r\n", "1".repeat(130));
        b.absorb(long.as_bytes(), Instant::now());
        assert_eq!(b.port.stats().refused_count(Refusal::TooLong), 1);
    }

    #[test]
    fn jumps_and_backward_packets_are_refused() {
        let mut b = beacon();
        let now = Instant::now();
        report(b.absorb(csv(10, 0, 39.79, -119.97, 1300.0).as_bytes(), now));
        // 0.01 degree of latitude (1.1 km) in a second.
        let t = b.absorb(csv(11, 1, 39.80, -119.97, 1300.0).as_bytes(), now);
        assert_eq!(t, Turn::Quiet);
        // 200 m down in two seconds.
        assert_eq!(
            b.absorb(csv(12, 2, 39.79, -119.97, 1100.0).as_bytes(), now),
            Turn::Quiet
        );
        // The packet count going backwards.
        assert_eq!(
            b.absorb(csv(9, 3, 39.79, -119.97, 1290.0).as_bytes(), now),
            Turn::Quiet
        );
        assert_eq!(b.port.stats().refused_count(Refusal::Implausible), 3);
        // A plausible descent is accepted: 40 m in 4 s, 30 m sideways.
        let r = report(b.absorb(csv(13, 4, 39.79027, -119.97, 1260.0).as_bytes(), now));
        assert_eq!(r.packet, Some(13));
        assert!(b
            .port
            .stats()
            .snapshot()
            .last_refusal
            .unwrap()
            .contains("packet 9 after packet 10"));
    }

    #[test]
    fn three_consistent_reports_make_a_new_track() {
        let mut p = Plausibility::default();
        let now = Instant::now();
        let at = |packet: u32, s: f64, lat: f64| RawReport {
            position: LatLon::new(lat, -119.97),
            alt_m: 1300.0,
            packet: Some(packet),
            time_s: Some(s),
        };
        // The first report was far off; the real ones keep being refused
        // until three of them agree.
        p.check(at(1, 0.0, 40.5), now).unwrap();
        assert!(p.check(at(2, 1.0, 39.79), now).is_err());
        assert!(p.check(at(3, 2.0, 39.79), now).is_err());
        p.check(at(4, 3.0, 39.79), now).unwrap();
        p.check(at(5, 4.0, 39.79), now).unwrap();
        assert!(
            p.check(at(6, 5.0, 40.5), now).is_err(),
            "the old track is gone"
        );
    }

    #[test]
    fn midnight_is_not_a_day_long_gap() {
        let mut p = Plausibility::default();
        let now = Instant::now();
        let at = |s: f64, lat: f64| RawReport {
            position: LatLon::new(lat, -119.97),
            alt_m: 1300.0,
            packet: None,
            time_s: Some(s),
        };
        p.check(at(86_399.0, 39.79), now).unwrap();
        // 2 s later by the CanSat's clock, 1.1 km away: a jump.
        assert!(p.check(at(1.0, 39.80), now).is_err());
    }

    #[test]
    fn random_bytes_and_floods_leave_the_next_report_accepted() {
        let seed: u64 = rand::rng().random();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut b = beacon();
        let now = Instant::now();
        let noise: Vec<u8> = (0..5000).map(|_| rng.random()).collect();
        b.absorb(&noise, now);
        b.absorb(&vec![b'7'; 10_000], now);
        b.absorb(
            &as_7e1_read_as_8n1(csv(1, 0, 39.79, -119.97, 1300.0).as_bytes()),
            now,
        );
        b.absorb(b"NEVADASAT,18:00:0", now); // cut by the next line's '$'
        let snap = b.port.stats().snapshot();
        assert!(snap.refused >= 2, "seed {seed}: {snap:?}");
        assert_eq!(snap.good, 0, "seed {seed}: noise became a report");
        let gga = with_checksum("GPGGA,180431,3947.4394,N,11958.3730,W,1,07,1.1,1502.0,M,,M,,");
        let r = report(b.absorb(format!("{gga}\r\n").as_bytes(), now));
        assert!((r.alt_m - 1502.0).abs() < 1e-9, "seed {seed}");
        assert!(
            b.port.stats().refused_count(Refusal::Cut) >= 1,
            "seed {seed}"
        );
    }
}
