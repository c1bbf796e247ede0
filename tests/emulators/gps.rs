//! A Garmin GPS18 as docs/devices.md describes it: NMEA sentences at
//! 4800 8N1, each epoch a GGA, an RMC and Garmin's PGRME. It reports a
//! pose the test gives it at a fixed rate, or one epoch per fix handed to
//! it (the simulated world's fixes, one to one), or replays a capture line
//! by line. Whatever the driver sends it
//! (configuration sentences) is counted and otherwise ignored.

use super::nmea::{self, UtcTime};
use super::runner::SerialDevice;
use rover::devices::GpsFix;
use std::path::Path;
use std::time::{Duration, Instant};

#[derive(Debug)]
enum Source {
    /// Report `fix` every epoch (no fix: GGA quality 0, RMC `V`).
    Live,
    /// One epoch per `report` (the simulated world's own fixes, one to one).
    Pushed { due: bool },
    /// Lines of a capture, sent in order.
    Replay {
        lines: Vec<String>,
        next: usize,
        looping: bool,
    },
}

#[derive(Debug)]
pub struct GpsReceiver {
    source: Source,
    period: Duration,
    next_at: Option<Instant>,
    /// The fix reported from the next epoch on (live mode).
    pub fix: Option<GpsFix>,
    /// PGRME's horizontal and vertical error estimates, m.
    pub hpe_m: f64,
    pub vpe_m: f64,
    /// Send PGRME after GGA and RMC.
    pub garmin: bool,
    /// The talker ID (`GP`; `GN` for a multi-constellation receiver).
    pub talker: String,
    /// While true, nothing is sent (a receiver that lost power).
    pub silent: bool,
    last: Option<(GpsFix, Instant)>,
    /// Epochs (live) or lines (replay) sent so far.
    pub sent: u64,
    /// Bytes the driver sent to the receiver.
    pub bytes_from_driver: u64,
}

impl GpsReceiver {
    /// Reports `fix` at `rate_hz` epochs a second.
    pub fn live(rate_hz: f64, fix: Option<GpsFix>) -> Self {
        Self::with(Source::Live, rate_hz, fix)
    }

    /// Sends one epoch for each `report` call, when it comes.
    pub fn pushed() -> Self {
        Self::with(Source::Pushed { due: false }, 1.0, None)
    }

    /// A new fix (None: no fix) for the next epoch; in pushed mode, that
    /// epoch goes out at once.
    pub fn report(&mut self, fix: Option<GpsFix>) {
        self.fix = fix;
        if let Source::Pushed { due } = &mut self.source {
            *due = true;
        }
    }

    /// Replays the capture's lines (comments `#...` and blank lines left
    /// out) at `lines_per_s`, once or over and over.
    pub fn replay(capture: &str, lines_per_s: f64, looping: bool) -> Self {
        let lines = capture
            .lines()
            .map(|l| l.trim_end_matches(['\r', '\n']))
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .map(String::from)
            .collect();
        Self::with(
            Source::Replay {
                lines,
                next: 0,
                looping,
            },
            lines_per_s,
            None,
        )
    }

    /// `replay` from a capture file.
    pub fn replay_file(path: &Path, lines_per_s: f64, looping: bool) -> std::io::Result<Self> {
        let text = std::fs::read(path)?;
        Ok(Self::replay(
            &String::from_utf8_lossy(&text),
            lines_per_s,
            looping,
        ))
    }

    fn with(source: Source, rate: f64, fix: Option<GpsFix>) -> Self {
        Self {
            source,
            period: Duration::from_secs_f64(1.0 / rate.max(1e-3)),
            next_at: None,
            fix,
            hpe_m: 3.0,
            vpe_m: 4.5,
            garmin: true,
            talker: "GP".into(),
            silent: false,
            last: None,
            sent: 0,
            bytes_from_driver: 0,
        }
    }

    /// Whether a replay has sent its last line.
    pub fn replay_done(&self) -> bool {
        matches!(&self.source, Source::Replay { lines, next, looping: false } if *next >= lines.len())
    }

    /// One epoch of the live receiver: GGA, RMC (+ PGRME).
    fn epoch(&mut self, now: Instant, out: &mut Vec<u8>) {
        let time = UtcTime::now();
        let fix = self.fix.filter(|f| f.quality > 0);
        let (speed, course) = match (fix, self.last) {
            (Some(f), Some((prev, at))) => motion(&prev, &f, now.duration_since(at)),
            _ => (0.0, 0.0),
        };
        out.extend_from_slice(nmea::gga(&self.talker, &time, self.fix.as_ref()).as_bytes());
        out.extend_from_slice(
            nmea::rmc(&self.talker, &time, fix.as_ref(), speed, course).as_bytes(),
        );
        if self.garmin {
            out.extend_from_slice(nmea::pgrme(self.hpe_m, self.vpe_m).as_bytes());
        }
        self.last = fix.map(|f| (f, now));
        self.sent += 1;
    }
}

/// Speed (m/s) and course (true degrees) between two fixes, on a local
/// flat approximation (fixes are a fraction of a second apart).
fn motion(a: &GpsFix, b: &GpsFix, dt: Duration) -> (f64, f64) {
    let dt = dt.as_secs_f64();
    if dt <= 0.0 {
        return (0.0, 0.0);
    }
    let north = (b.position.lat - a.position.lat) * 111_320.0;
    let east = (b.position.lon - a.position.lon) * 111_320.0 * a.position.lat.to_radians().cos();
    let dist = north.hypot(east);
    (dist / dt, east.atan2(north).to_degrees().rem_euclid(360.0))
}

impl SerialDevice for GpsReceiver {
    fn receive(&mut self, bytes: &[u8], _now: Instant, _out: &mut Vec<u8>) {
        self.bytes_from_driver += bytes.len() as u64;
    }

    fn tick(&mut self, now: Instant, out: &mut Vec<u8>) {
        if let Source::Pushed { due } = &mut self.source {
            if std::mem::take(due) && !self.silent {
                self.epoch(now, out);
            }
            return;
        }
        let due = *self.next_at.get_or_insert(now);
        if now < due {
            return;
        }
        // Keep the rate without bursts after a stall.
        self.next_at = Some((due + self.period).max(now));
        if self.silent {
            return;
        }
        match &mut self.source {
            Source::Live | Source::Pushed { .. } => self.epoch(now, out),
            Source::Replay {
                lines,
                next,
                looping,
            } => {
                if *next >= lines.len() && *looping {
                    *next = 0;
                }
                if let Some(line) = lines.get(*next) {
                    out.extend_from_slice(line.as_bytes());
                    out.extend_from_slice(b"\r\n");
                    *next += 1;
                    self.sent += 1;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulators::nmea::checksum;
    use crate::emulators::runner::Emulator;
    use crate::emulators::test_support::{scratch, Client};
    use rover::geo::LatLon;

    fn checked(line: &str) -> &str {
        let star = line.rfind('*').expect("a checksum");
        let sum = u8::from_str_radix(&line[star + 1..], 16).expect("hex checksum");
        assert_eq!(sum, checksum(&line.as_bytes()[1..star]), "{line}");
        assert!(line.len() <= 80, "{} chars: {line}", line.len());
        &line[1..star]
    }

    fn fix(lat: f64, lon: f64) -> GpsFix {
        GpsFix {
            position: LatLon::new(lat, lon),
            alt_m: 1231.5,
            quality: 1,
            sats: 9,
            hdop: 0.9,
        }
    }

    #[test]
    fn reports_the_given_pose_as_gga_rmc_and_pgrme_with_checksums() {
        let dir = scratch("gps-live");
        let emu = Emulator::spawn(
            &dir,
            "gps",
            GpsReceiver::live(5.0, Some(fix(39.7905, -119.973))),
        )
        .expect("emulator");
        let mut c = Client::open(emu.link(), 4800);
        // Sync on a GGA: the first epoch may have gone before we opened.
        while !c.read_line().starts_with("$GPGGA") {}
        let rmc = c.read_line();
        let pgrme = c.read_line();
        let gga = c.read_line();
        let f: Vec<&str> = checked(&gga).split(',').collect();
        assert_eq!(
            &f[..10],
            [
                "GPGGA",
                f[1],
                "3947.43000",
                "N",
                "11958.38000",
                "W",
                "1",
                "09",
                "0.9",
                "1231.5"
            ]
        );
        let f: Vec<&str> = checked(&rmc).split(',').collect();
        assert_eq!(
            (f[0], f[2], f[3], f[5]),
            ("GPRMC", "A", "3947.43000", "11958.38000")
        );
        assert_eq!(checked(&pgrme), "PGRME,3.0,M,4.5,M,5.4,M");
        // A new pose shows in the next epochs; losing the fix is said so.
        emu.device().fix = Some(fix(39.8, -119.9));
        while !c.read_line().contains("3948.00000,N,11954.00000,W") {}
        emu.device().fix = None;
        loop {
            let l = c.read_line();
            if l.starts_with("$GPGGA") && checked(&l).split(',').nth(6) == Some("0") {
                break;
            }
        }
        let rmc = c.read_line();
        assert_eq!(checked(&rmc).split(',').nth(2), Some("V"), "{rmc}");
        // What the driver sends is only counted; the line settings it
        // asked for are seen from the emulator's side.
        c.send(b"$PGRMO,,2\r\n");
        let deadline = Instant::now() + Duration::from_secs(10);
        while emu.device().bytes_from_driver < 11 || emu.stats().line.is_none() {
            assert!(
                Instant::now() < deadline,
                "timed out waiting for the driver's bytes: {:?}",
                emu.stats()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        assert_eq!(emu.stats().line.map(|l| l.baud), Some(4800));
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn in_pushed_mode_each_report_is_one_epoch() {
        let dir = scratch("gps-pushed");
        let emu = Emulator::spawn(&dir, "gps", GpsReceiver::pushed()).expect("emulator");
        let mut c = Client::open(emu.link(), 4800);
        assert_eq!(
            c.read_for(Duration::from_millis(300)),
            b"",
            "nothing unasked"
        );
        emu.device().report(Some(fix(39.7905, -119.973)));
        assert!(c.read_line().starts_with("$GPGGA,"));
        assert!(c.read_line().starts_with("$GPRMC,"));
        assert!(c.read_line().starts_with("$PGRME,"));
        assert_eq!(
            c.read_for(Duration::from_millis(300)),
            b"",
            "one epoch per report"
        );
        assert_eq!(emu.device().sent, 1);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn replays_a_real_capture_line_by_line() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/nmea/garmin17n.log");
        let text = std::fs::read_to_string(&path).expect("GPSD capture in tests/data/nmea");
        let expected: Vec<&str> = text
            .lines()
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .collect();
        let dir = scratch("gps-replay");
        // Held silent until the client is there, so no line is lost.
        let mut receiver = GpsReceiver::replay_file(&path, 200.0, false).expect("capture");
        receiver.silent = true;
        let emu = Emulator::spawn(&dir, "gps", receiver).expect("emulator");
        let mut c = Client::open(emu.link(), 4800);
        emu.device().silent = false;
        let got: Vec<String> = expected.iter().map(|_| c.read_line()).collect();
        assert_eq!(got, expected);
        assert!(emu.device().replay_done());
        let _ = std::fs::remove_dir_all(dir);
    }
}
