//! Decoding a recorded NMEA capture into fixes (`comeback gps-decode`):
//! the same framing and sentence checks as the GPS driver, one fix per GGA
//! or RMC sentence that carries one, and counts of everything refused.
//! Lines starting with `#` are comments (the GPSD captures have them).
//!
//! A fix's time is RFC 3339 UTC once an RMC has given the date (a GGA
//! after midnight but before the next RMC gets the next day), else the
//! time of day alone.

use super::line_reader::{ascii_text, Framed, LineReader};
use super::link_stats::Refusal;
use super::nmea::{self, Date, Sentence, TimeOfDay};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Which sentence a fix came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FixSource {
    #[serde(rename = "GGA")]
    Gga,
    #[serde(rename = "RMC")]
    Rmc,
}

/// One fix, as `gps-decode` prints it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecodedFix {
    /// `YYYY-MM-DDTHH:MM:SS.sssZ` when the date is known, else
    /// `HH:MM:SS.sss`; null when the sentence had no time.
    pub time: Option<String>,
    pub lat: f64,
    pub lon: f64,
    /// Above mean sea level (GGA only).
    pub alt_m: Option<f64>,
    /// GGA's fix quality; for RMC the quality its mode stands for.
    pub quality: u8,
    pub sats: Option<u8>,
    pub hdop: Option<f64>,
    /// `GGA` or `RMC`.
    pub source: FixSource,
    /// The line of the capture it came from, counting from 1.
    pub line: usize,
}

/// What a capture held besides its fixes.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct DecodeCounts {
    pub lines: usize,
    pub comments: usize,
    /// Sentences that passed every check (fixes included).
    pub sentences: usize,
    pub fixes: usize,
    /// GGA with quality 0, RMC with status V.
    pub no_fix: usize,
    /// Refused lines by reason.
    pub refused: BTreeMap<&'static str, usize>,
    pub bytes_discarded: usize,
}

impl DecodeCounts {
    pub fn refused_total(&self) -> usize {
        self.refused.values().sum()
    }
}

/// Feeds a capture line by line.
#[derive(Debug)]
pub struct CaptureDecoder {
    reader: LineReader,
    /// The latest RMC date, and the time of day it was given at.
    date: Option<(Date, f64)>,
    counts: DecodeCounts,
    framed: Vec<Framed>,
}

impl Default for CaptureDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl CaptureDecoder {
    pub fn new() -> Self {
        Self {
            reader: LineReader::with_start(nmea::MAX_LINE_LEN, b'$'),
            date: None,
            counts: DecodeCounts::default(),
            framed: Vec::new(),
        }
    }

    pub fn counts(&self) -> &DecodeCounts {
        &self.counts
    }

    fn refuse(&mut self, reason: Refusal) {
        *self.counts.refused.entry(reason.name()).or_default() += 1;
    }

    /// One line of the capture, without its `\n`. Returns the fixes it held.
    pub fn feed_line(&mut self, raw: &[u8]) -> Vec<DecodedFix> {
        self.counts.lines += 1;
        let line_no = self.counts.lines;
        if raw.first() == Some(&b'#') {
            self.counts.comments += 1;
            return Vec::new();
        }
        let mut framed = std::mem::take(&mut self.framed);
        framed.clear();
        self.reader.push(raw, &mut framed);
        // The capture's line ends every line: a sentence cut by the end of
        // its line is refused here, not glued to the next one.
        self.reader.push(b"\n", &mut framed);
        let mut fixes = Vec::new();
        for f in framed.drain(..) {
            match f {
                Framed::Discarded(n) => self.counts.bytes_discarded += n,
                Framed::Refused(reason, _) => self.refuse(reason),
                Framed::Line(bytes) => {
                    if let Some(fix) = self.sentence(&bytes, line_no) {
                        fixes.push(fix);
                    }
                }
            }
        }
        self.framed = framed;
        fixes
    }

    fn sentence(&mut self, bytes: &[u8], line: usize) -> Option<DecodedFix> {
        let Ok(text) = ascii_text(bytes) else {
            self.refuse(Refusal::NotAscii);
            return None;
        };
        let sentence = match nmea::parse_sentence(text) {
            Ok(s) => s,
            Err(e) => {
                self.refuse(e.reason);
                return None;
            }
        };
        self.counts.sentences += 1;
        let fix = match sentence {
            Sentence::Gga(g) => match g.position.filter(|_| g.has_fix()) {
                Some(p) => Some(DecodedFix {
                    time: self.stamp(g.time, None),
                    lat: p.lat,
                    lon: p.lon,
                    alt_m: g.alt_m,
                    quality: g.quality,
                    sats: g.sats,
                    hdop: g.hdop,
                    source: FixSource::Gga,
                    line,
                }),
                None => {
                    self.counts.no_fix += 1;
                    None
                }
            },
            Sentence::Rmc(r) => {
                if let (Some(d), Some(t)) = (r.date, r.time) {
                    self.date = Some((d, t.seconds_of_day()));
                }
                match r.position.filter(|_| r.has_fix()) {
                    Some(p) => Some(DecodedFix {
                        time: self.stamp(r.time, r.date),
                        lat: p.lat,
                        lon: p.lon,
                        alt_m: None,
                        quality: r.quality(),
                        sats: None,
                        hdop: None,
                        source: FixSource::Rmc,
                        line,
                    }),
                    None => {
                        self.counts.no_fix += 1;
                        None
                    }
                }
            }
            Sentence::Pgrme(_) | Sentence::Other { .. } => None,
        };
        if fix.is_some() {
            self.counts.fixes += 1;
        }
        fix
    }

    /// The fix's time: with the sentence's own date, or the latest RMC's
    /// (a day later when the clock has wrapped past midnight since).
    fn stamp(&self, time: Option<TimeOfDay>, own_date: Option<Date>) -> Option<String> {
        let time = time?;
        let date = match (own_date, self.date) {
            (Some(d), _) => Some(d),
            (None, Some((d, at))) if time.seconds_of_day() + 43_200.0 < at => Some(d.next()),
            (None, Some((d, _))) => Some(d),
            (None, None) => None,
        };
        Some(match date {
            Some(d) => format!("{d}T{time}Z"),
            None => time.to_string(),
        })
    }
}

/// Decodes a whole capture.
pub fn decode_capture(bytes: &[u8]) -> (Vec<DecodedFix>, DecodeCounts) {
    let mut decoder = CaptureDecoder::new();
    let mut fixes = Vec::new();
    let mut lines: Vec<&[u8]> = bytes.split(|b| *b == b'\n').collect();
    if lines.last().is_some_and(|l| l.is_empty()) {
        lines.pop();
    }
    for line in lines {
        fixes.extend(decoder.feed_line(line));
    }
    (fixes, decoder.counts().clone())
}

/// Conformance with GPSD's own decoding of the same captures
/// (`tests/data/nmea/NAME.log` and `NAME.log.chk`; the format is in
/// `tests/data/README.md`): every TPV report that follows a GGA or
/// RMC line must match our fix from that line to 1e-6 degree, and every TPV
/// stamped with a time of day our latest fix shares must match that fix.
/// Returns the number of TPVs compared.
pub fn compare_with_gpsd(log: &[u8], chk: &[u8], fixes: &[DecodedFix]) -> Result<usize, String> {
    fn text(l: &[u8]) -> String {
        String::from_utf8_lossy(l.strip_suffix(b"\r").unwrap_or(l)).to_string()
    }
    fn time_of_day(t: &str) -> &str {
        let t = t.split_once('T').map_or(t, |(_, rest)| rest);
        t.get(..8).unwrap_or(t)
    }
    let log_lines: Vec<String> = log.split(|b| *b == b'\n').map(text).collect();
    let mut next_log = 0usize;
    // The log line (1-based) of the latest NMEA line in the .chk, and
    // whether it was a GGA or RMC.
    let mut prev: Option<(usize, bool)> = None;
    let mut compared = 0;
    for raw in chk.split(|b| *b == b'\n') {
        let line = text(raw);
        if line.trim().is_empty() {
            continue;
        }
        if !line.starts_with('{') {
            let at = log_lines[next_log..]
                .iter()
                .position(|l| *l == line)
                .ok_or_else(|| format!("the .chk line {line:?} is not in the log"))?;
            next_log += at + 1;
            let gga_or_rmc = line.len() > 6 && matches!(&line[3..6], "GGA" | "RMC");
            prev = Some((next_log, gga_or_rmc));
            continue;
        }
        let v: serde_json::Value =
            serde_json::from_str(&line).map_err(|e| format!("{line}: {e}"))?;
        let (Some(lat), Some(lon)) = (v["lat"].as_f64(), v["lon"].as_f64()) else {
            continue;
        };
        if v["class"] != "TPV" {
            continue;
        }
        let Some((log_line, direct)) = prev else {
            continue;
        };
        let ours = if direct {
            Some(
                fixes
                    .iter()
                    .find(|f| f.line == log_line)
                    .ok_or_else(|| format!("GPSD has a fix from line {log_line}, we have none"))?,
            )
        } else {
            let latest = fixes.iter().rev().find(|f| f.line <= log_line);
            match (v["time"].as_str(), latest.and_then(|f| f.time.as_deref())) {
                (Some(theirs), Some(t)) if time_of_day(theirs) == time_of_day(t) => latest,
                _ => None,
            }
        };
        if let Some(f) = ours {
            if (f.lat - lat).abs() > 1e-6 || (f.lon - lon).abs() > 1e-6 {
                return Err(format!(
                    "line {}: ours {},{} but GPSD {lat},{lon}",
                    f.line, f.lat, f.lon
                ));
            }
            compared += 1;
        }
    }
    Ok(compared)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drivers::nmea::with_checksum;

    #[test]
    fn every_gpsd_capture_decodes_to_gpsd_positions() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/nmea");
        let mut total = 0;
        let mut files = 0;
        for entry in std::fs::read_dir(&dir).expect("tests/data/nmea") {
            let path = entry.unwrap().path();
            if path.extension().and_then(|e| e.to_str()) != Some("log") {
                continue;
            }
            let name = path.file_name().unwrap().to_string_lossy().to_string();
            let log = std::fs::read(&path).unwrap();
            let chk = std::fs::read(path.with_extension("log.chk")).unwrap();
            let (fixes, counts) = decode_capture(&log);
            let compared =
                compare_with_gpsd(&log, &chk, &fixes).unwrap_or_else(|e| panic!("{name}: {e}"));
            eprintln!(
                "{name}: {compared} GPSD fixes agree; {} fixes, refused {:?}",
                counts.fixes, counts.refused
            );
            assert!(compared >= 1, "{name}: no fix compared ({counts:?})");
            match name.as_str() {
                // Damaged sentences: a truncated checksum, an empty one,
                // and a line that lost its start.
                "garmin48.log" | "garmin-geko201.log" => {
                    assert!(
                        counts.refused.contains_key("no_checksum"),
                        "{name}: {counts:?}"
                    )
                }
                "foretrex-201.log" => assert!(counts.bytes_discarded > 0, "{name}: {counts:?}"),
                _ => {}
            }
            total += compared;
            files += 1;
        }
        assert_eq!(files, 9, "the nine GPSD captures");
        assert!(total >= 50, "only {total} fixes compared");
    }

    #[test]
    fn fixes_get_the_date_once_an_rmc_gave_it() {
        let capture = [
            "# a comment".to_string(),
            with_checksum("GPGGA,235959,5213.1439,N,02100.6511,E,1,08,0.9,137.2,M,36.2,M,,"),
            with_checksum("GPRMC,235959.5,A,5213.1439,N,02100.6511,E,0,0,311299,,"),
            with_checksum("GPGGA,000000.25,5213.1439,N,02100.6511,E,1,08,0.9,137.2,M,36.2,M,,"),
        ]
        .join("\r\n");
        let (fixes, counts) = decode_capture(capture.as_bytes());
        let times: Vec<_> = fixes.iter().map(|f| f.time.clone().unwrap()).collect();
        assert_eq!(
            times,
            vec![
                "23:59:59.000",
                "1999-12-31T23:59:59.500Z",
                "2000-01-01T00:00:00.250Z"
            ]
        );
        assert_eq!(fixes[1].source, FixSource::Rmc);
        assert_eq!(fixes[1].alt_m, None);
        assert_eq!(fixes[2].line, 4);
        assert_eq!(
            (counts.comments, counts.fixes, counts.refused_total()),
            (1, 3, 0)
        );
    }

    #[test]
    fn damaged_lines_are_counted_and_skipped() {
        let good = with_checksum("GPGGA,093802,5213.1439,N,02100.6511,E,2,10,0.9,137.2,M,36.2,M,,");
        let capture = [
            good.replace("*43", "*7"),
            "4.4343,N,01025.5386,E,200002,A,D*48".to_string(),
            "$GPBOD,,T,,M,,*".to_string(),
            good.replace("5213", "5\u{e9}13"),
            good.replace("*43", "*44"),
            with_checksum("GPGGA,093802,,,,,0,00,,,M,,M,,"),
            good.clone(),
        ]
        .join("\n");
        let (fixes, counts) = decode_capture(capture.as_bytes());
        assert_eq!(fixes.len(), 1);
        assert_eq!(fixes[0].line, 7);
        assert_eq!(counts.refused.get("no_checksum"), Some(&2));
        assert_eq!(counts.refused.get("checksum"), Some(&1));
        assert_eq!(counts.refused.get("not_ascii"), Some(&1));
        assert_eq!(counts.no_fix, 1);
        assert!(counts.bytes_discarded > 0, "the line without '$'");
    }
}
