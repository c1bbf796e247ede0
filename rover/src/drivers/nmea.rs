//! NMEA 0183 sentences, as the rover's GPS, the CanSat's beacon and
//! `comeback gps-decode` read them: `$` address, fields, `*hh` checksum.
//! The checksum is required, a sentence is at most 82 characters with its
//! line end, and every field is checked before it is believed: a refusal
//! names the reason (for the link counters) and what was wrong.
//!
//! Decoded: GGA (position, fix quality, satellites, HDOP, altitude), RMC
//! (position, status, date) and Garmin's PGRME (estimated errors). Any
//! talker ID is accepted (`GP`, `GN`, `GL`, ...); other sentence types are
//! recognised as well-formed and left alone.

use super::link_stats::Refusal;
use crate::geo::LatLon;
use std::fmt;

/// The longest sentence NMEA 0183 allows, `$` to line end inclusive.
pub const MAX_SENTENCE_LEN: usize = 82;
/// The same without the `\r\n`: what a line reader may hand over.
pub const MAX_LINE_LEN: usize = MAX_SENTENCE_LEN - 2;

/// Why a sentence was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{reason}: {message}")]
pub struct NmeaError {
    pub reason: Refusal,
    pub message: String,
}

impl NmeaError {
    fn new(reason: Refusal, message: impl Into<String>) -> Self {
        Self {
            reason,
            message: message.into(),
        }
    }
}

/// UTC time of day from a sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeOfDay {
    pub hour: u8,
    pub minute: u8,
    /// Seconds with their fraction, 0 <= s < 61 (a leap second is allowed).
    pub second: f64,
}

impl TimeOfDay {
    pub fn seconds_of_day(&self) -> f64 {
        f64::from(self.hour) * 3600.0 + f64::from(self.minute) * 60.0 + self.second
    }
}

impl fmt::Display for TimeOfDay {
    /// `HH:MM:SS.sss`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Milliseconds, truncated as receivers report them (a second of
        // 59.9996 must not print as 60.000).
        let millis = (self.second * 1000.0 + 1e-6).floor() as u32;
        write!(
            f,
            "{:02}:{:02}:{:02}.{:03}",
            self.hour,
            self.minute,
            millis / 1000,
            millis % 1000
        )
    }
}

/// A calendar date (UTC) from an RMC sentence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Date {
    pub year: u16,
    pub month: u8,
    pub day: u8,
}

impl Date {
    pub fn days_in_month(year: u16, month: u8) -> u8 {
        match month {
            4 | 6 | 9 | 11 => 30,
            2 if year.is_multiple_of(4)
                && (!year.is_multiple_of(100) || year.is_multiple_of(400)) =>
            {
                29
            }
            2 => 28,
            _ => 31,
        }
    }

    /// The day after.
    pub fn next(self) -> Date {
        if self.day < Self::days_in_month(self.year, self.month) {
            Date {
                day: self.day + 1,
                ..self
            }
        } else if self.month < 12 {
            Date {
                month: self.month + 1,
                day: 1,
                ..self
            }
        } else {
            Date {
                year: self.year + 1,
                month: 1,
                day: 1,
            }
        }
    }
}

impl fmt::Display for Date {
    /// `YYYY-MM-DD`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:04}-{:02}-{:02}", self.year, self.month, self.day)
    }
}

/// GGA: the fix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gga {
    pub time: Option<TimeOfDay>,
    pub position: Option<LatLon>,
    /// 0 no fix, 1 GPS, 2 DGPS, 3 PPS, 4 RTK, 5 float RTK, 6 estimated,
    /// 7 manual input, 8 simulator.
    pub quality: u8,
    pub sats: Option<u8>,
    pub hdop: Option<f64>,
    /// Above mean sea level, metres.
    pub alt_m: Option<f64>,
}

impl Gga {
    /// A position the receiver claims to have fixed (any quality but 0).
    pub fn has_fix(&self) -> bool {
        self.quality != 0 && self.position.is_some()
    }

    /// A fix the rover may navigate by: measured, not estimated, typed in
    /// or simulated (qualities 6, 7 and 8).
    pub fn is_navigation_fix(&self) -> bool {
        self.has_fix() && (1..=5).contains(&self.quality)
    }
}

/// RMC: the recommended minimum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rmc {
    pub time: Option<TimeOfDay>,
    /// Status `A` (true) or `V`.
    pub active: bool,
    pub position: Option<LatLon>,
    pub date: Option<Date>,
    /// NMEA 2.3 mode: `A` autonomous, `D` differential, `E` estimated,
    /// `M` manual, `S` simulator, `N` not valid.
    pub mode: Option<char>,
}

impl Rmc {
    /// Status `A` with a position and no mode saying otherwise.
    pub fn has_fix(&self) -> bool {
        self.active && self.position.is_some() && self.mode != Some('N')
    }

    /// The GGA quality the mode corresponds to (1 when there is no mode).
    pub fn quality(&self) -> u8 {
        match self.mode {
            Some('D') => 2,
            Some('E') => 6,
            Some('M') => 7,
            Some('S') => 8,
            _ => 1,
        }
    }

    pub fn is_navigation_fix(&self) -> bool {
        self.has_fix() && (1..=5).contains(&self.quality())
    }
}

/// Garmin's PGRME: estimated position errors, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pgrme {
    pub horizontal_m: Option<f64>,
    pub vertical_m: Option<f64>,
    pub spherical_m: Option<f64>,
}

/// One decoded sentence.
#[derive(Debug, Clone, PartialEq)]
pub enum Sentence {
    Gga(Gga),
    Rmc(Rmc),
    Pgrme(Pgrme),
    /// A well-formed sentence of a type we do not use (GSV, GLL, ...).
    Other {
        address: String,
    },
}

/// XOR of the bytes, as NMEA checksums are computed.
pub fn checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0, |acc, b| acc ^ b)
}

/// `$BODY*hh` for a body: how emulators and tests build sentences.
pub fn with_checksum(body: &str) -> String {
    format!("${body}*{:02X}", checksum(body.as_bytes()))
}

/// Splits `$BODY*hh` into BODY after checking the checksum.
pub fn verify(line: &str) -> Result<&str, NmeaError> {
    if line.len() + 2 > MAX_SENTENCE_LEN {
        return Err(NmeaError::new(
            Refusal::TooLong,
            format!(
                "{} characters with its line end; NMEA allows {MAX_SENTENCE_LEN}",
                line.len() + 2
            ),
        ));
    }
    let Some(rest) = line.strip_prefix('$') else {
        return Err(NmeaError::new(
            Refusal::Malformed,
            "a sentence starts with '$'",
        ));
    };
    let Some((body, sum)) = rest.rsplit_once('*') else {
        return Err(NmeaError::new(Refusal::NoChecksum, "no '*hh' checksum"));
    };
    if sum.len() != 2 || !sum.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(NmeaError::new(
            Refusal::NoChecksum,
            format!("checksum '*{sum}' is not two hex digits"),
        ));
    }
    let stated = u8::from_str_radix(sum, 16)
        .map_err(|_| NmeaError::new(Refusal::NoChecksum, "checksum not hex"))?;
    let actual = checksum(body.as_bytes());
    if stated != actual {
        return Err(NmeaError::new(
            Refusal::Checksum,
            format!("says *{stated:02X}, the sentence sums to *{actual:02X}"),
        ));
    }
    Ok(body)
}

/// Parses one sentence (a line without its line end).
pub fn parse_sentence(line: &str) -> Result<Sentence, NmeaError> {
    let body = verify(line)?;
    let fields: Vec<&str> = body.split(',').collect();
    let address = fields[0];
    let standard = address.len() == 5;
    let proprietary = address.starts_with('P') && (4..=8).contains(&address.len());
    if !(standard || proprietary)
        || !address
            .bytes()
            .all(|b| b.is_ascii_uppercase() || b.is_ascii_digit())
    {
        return Err(NmeaError::new(
            Refusal::Malformed,
            format!("address {address:?} is not a talker and sentence type"),
        ));
    }
    if address == "PGRME" {
        return parse_pgrme(&fields).map(Sentence::Pgrme);
    }
    if standard && !proprietary {
        match &address[2..] {
            "GGA" => return parse_gga(&fields).map(Sentence::Gga),
            "RMC" => return parse_rmc(&fields).map(Sentence::Rmc),
            _ => {}
        }
    }
    Ok(Sentence::Other {
        address: address.to_string(),
    })
}

fn malformed(what: impl Into<String>) -> NmeaError {
    NmeaError::new(Refusal::Malformed, what)
}

fn out_of_range(what: impl Into<String>) -> NmeaError {
    NmeaError::new(Refusal::OutOfRange, what)
}

fn need_fields(fields: &[&str], n: usize, kind: &str) -> Result<(), NmeaError> {
    if fields.len() < n {
        return Err(malformed(format!(
            "{kind} has {} fields, needs at least {}",
            fields.len() - 1,
            n - 1
        )));
    }
    Ok(())
}

/// A plain decimal number: optional sign, digits, optional fraction. No
/// exponents, infinities or NaN, which `str::parse` would let through.
pub fn parse_decimal(s: &str) -> Option<f64> {
    let digits = s.strip_prefix(['-', '+']).unwrap_or(s);
    let (int, frac) = digits.split_once('.').unwrap_or((digits, ""));
    if int.is_empty() && frac.is_empty() {
        return None;
    }
    if !int.bytes().chain(frac.bytes()).all(|b| b.is_ascii_digit()) {
        return None;
    }
    s.parse().ok()
}

fn optional_number(s: &str, what: &str, range: (f64, f64)) -> Result<Option<f64>, NmeaError> {
    if s.is_empty() {
        return Ok(None);
    }
    let v = parse_decimal(s).ok_or_else(|| malformed(format!("{what} {s:?} is not a number")))?;
    if v < range.0 || v > range.1 {
        return Err(out_of_range(format!(
            "{what} {v} is outside {}..={}",
            range.0, range.1
        )));
    }
    Ok(Some(v))
}

/// `hhmmss` with an optional fraction.
pub fn parse_time(s: &str) -> Result<Option<TimeOfDay>, NmeaError> {
    if s.is_empty() {
        return Ok(None);
    }
    let bad = || malformed(format!("time {s:?} is not hhmmss[.sss]"));
    let (whole, frac) = s.split_once('.').unwrap_or((s, ""));
    if whole.len() != 6
        || !whole.bytes().all(|b| b.is_ascii_digit())
        || !frac.bytes().all(|b| b.is_ascii_digit())
    {
        return Err(bad());
    }
    let num = |r: std::ops::Range<usize>| whole[r].parse::<u8>().map_err(|_| bad());
    let (hour, minute, sec) = (num(0..2)?, num(2..4)?, num(4..6)?);
    let second = if frac.is_empty() {
        f64::from(sec)
    } else {
        format!("{sec}.{frac}").parse().map_err(|_| bad())?
    };
    if hour > 23 || minute > 59 || second >= 61.0 {
        return Err(out_of_range(format!("time {s:?} is not a time of day")));
    }
    Ok(Some(TimeOfDay {
        hour,
        minute,
        second,
    }))
}

/// `ddmmyy`; years 80-99 are 19xx, 00-79 20xx.
pub fn parse_date(s: &str) -> Result<Option<Date>, NmeaError> {
    if s.is_empty() {
        return Ok(None);
    }
    if s.len() != 6 || !s.bytes().all(|b| b.is_ascii_digit()) {
        return Err(malformed(format!("date {s:?} is not ddmmyy")));
    }
    let num = |r: std::ops::Range<usize>| s[r].parse::<u8>().unwrap_or(0);
    let (day, month, yy) = (num(0..2), num(2..4), num(4..6));
    let year = if yy >= 80 {
        1900 + u16::from(yy)
    } else {
        2000 + u16::from(yy)
    };
    if !(1..=12).contains(&month) || day == 0 || day > Date::days_in_month(year, month) {
        return Err(out_of_range(format!("date {s:?} is not a calendar day")));
    }
    Ok(Some(Date { year, month, day }))
}

/// `(d)ddmm.mmmm` plus hemisphere into signed degrees.
fn parse_angle(
    value: &str,
    hemi: &str,
    what: &str,
    max_deg: f64,
    hemis: [&str; 2],
) -> Result<Option<f64>, NmeaError> {
    if value.is_empty() && hemi.is_empty() {
        return Ok(None);
    }
    let bad = || {
        malformed(format!(
            "{what} {value:?},{hemi:?} is not (d)ddmm.mmmm and a hemisphere"
        ))
    };
    let (int, frac) = value.split_once('.').unwrap_or((value, ""));
    if int.len() < 2
        || int.len() > if max_deg > 90.0 { 5 } else { 4 }
        || !int.bytes().all(|b| b.is_ascii_digit())
        || !frac.bytes().all(|b| b.is_ascii_digit())
    {
        return Err(bad());
    }
    let split = int.len() - 2;
    let degrees: f64 = if split == 0 {
        0.0
    } else {
        int[..split].parse().map_err(|_| bad())?
    };
    let minutes: f64 = value[split..].parse().map_err(|_| bad())?;
    let sign = if hemi == hemis[0] {
        1.0
    } else if hemi == hemis[1] {
        -1.0
    } else {
        return Err(bad());
    };
    if minutes >= 60.0 {
        return Err(out_of_range(format!(
            "{what} {value:?} has {minutes} minutes"
        )));
    }
    let deg = degrees + minutes / 60.0;
    if deg > max_deg {
        return Err(out_of_range(format!(
            "{what} {value:?} is {deg} degrees, beyond {max_deg}"
        )));
    }
    Ok(Some(sign * deg))
}

fn parse_position(f: &[&str]) -> Result<Option<LatLon>, NmeaError> {
    let lat = parse_angle(f[0], f[1], "latitude", 90.0, ["N", "S"])?;
    let lon = parse_angle(f[2], f[3], "longitude", 180.0, ["E", "W"])?;
    match (lat, lon) {
        (Some(lat), Some(lon)) => Ok(Some(LatLon::new(lat, lon))),
        (None, None) => Ok(None),
        _ => Err(malformed("latitude without longitude or the reverse")),
    }
}

fn parse_gga(f: &[&str]) -> Result<Gga, NmeaError> {
    need_fields(f, 10, "GGA")?;
    let time = parse_time(f[1])?;
    let position = parse_position(&f[2..6])?;
    let quality = match f[6] {
        "" => 0,
        q if q.len() == 1 && q.as_bytes()[0].is_ascii_digit() => q.as_bytes()[0] - b'0',
        q => return Err(malformed(format!("fix quality {q:?} is not a digit"))),
    };
    if quality != 0 && position.is_none() {
        return Err(malformed(format!(
            "fix quality {quality} without a position"
        )));
    }
    let sats = match f[7] {
        "" => None,
        s => {
            let n: u8 = s
                .parse()
                .map_err(|_| malformed(format!("satellite count {s:?} is not a number")))?;
            if n > 99 {
                return Err(out_of_range(format!("{n} satellites")));
            }
            Some(n)
        }
    };
    let hdop = optional_number(f[8], "HDOP", (0.0, 999.0))?;
    let alt_m = optional_number(f[9], "altitude", (-1000.0, 100_000.0))?;
    if alt_m.is_some() && f.len() > 10 && !matches!(f[10], "M" | "") {
        return Err(malformed(format!("altitude unit {:?} is not M", f[10])));
    }
    Ok(Gga {
        time,
        position,
        quality,
        sats,
        hdop,
        alt_m,
    })
}

fn parse_rmc(f: &[&str]) -> Result<Rmc, NmeaError> {
    need_fields(f, 10, "RMC")?;
    let time = parse_time(f[1])?;
    let active = match f[2] {
        "A" => true,
        "V" => false,
        s => return Err(malformed(format!("status {s:?} is neither A nor V"))),
    };
    let position = parse_position(&f[3..7])?;
    if active && position.is_none() {
        return Err(malformed("status A without a position"));
    }
    optional_number(f[7], "speed", (0.0, 10_000.0))?;
    optional_number(f[8], "course", (0.0, 360.0))?;
    let date = parse_date(f[9])?;
    let mode = match f.get(12).copied() {
        None | Some("") => None,
        Some(m) if m.len() == 1 => m.chars().next(),
        Some(m) => return Err(malformed(format!("mode {m:?} is not one letter"))),
    };
    Ok(Rmc {
        time,
        active,
        position,
        date,
        mode,
    })
}

fn parse_pgrme(f: &[&str]) -> Result<Pgrme, NmeaError> {
    need_fields(f, 7, "PGRME")?;
    let err = |i: usize, what: &str| optional_number(f[i], what, (0.0, 100_000.0));
    Ok(Pgrme {
        horizontal_m: err(1, "horizontal error")?,
        vertical_m: err(3, "vertical error")?,
        spherical_m: err(5, "spherical error")?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const GGA: &str = "$GPGGA,093802,5213.1439,N,02100.6511,E,2,10,0.9,137.2,M,36.2,M,,*43";
    const RMC: &str = "$GPRMC,093802,A,5213.1439,N,02100.6511,E,000.0,226.0,160305,004.2,E,D*15";

    #[test]
    fn gga_decodes_like_gpsd() {
        let Sentence::Gga(g) = parse_sentence(GGA).unwrap() else {
            panic!("not a GGA")
        };
        let p = g.position.unwrap();
        // GPSD: lat 52.219065000, lon 21.010851667.
        assert!((p.lat - 52.219065).abs() < 1e-9, "{p:?}");
        assert!((p.lon - 21.010851667).abs() < 1e-9, "{p:?}");
        assert_eq!(
            (g.quality, g.sats, g.hdop, g.alt_m),
            (2, Some(10), Some(0.9), Some(137.2))
        );
        assert_eq!(g.time.unwrap().to_string(), "09:38:02.000");
        assert!(g.is_navigation_fix());
    }

    #[test]
    fn rmc_decodes_with_its_date_and_mode() {
        let Sentence::Rmc(r) = parse_sentence(RMC).unwrap() else {
            panic!("not an RMC")
        };
        assert!(r.active && r.has_fix());
        assert_eq!(
            r.date,
            Some(Date {
                year: 2005,
                month: 3,
                day: 16
            })
        );
        assert_eq!(r.quality(), 2);
        let south_west = with_checksum("GPRMC,000000.25,A,3348.452,S,11821.142,W,0,0,311299,,");
        let Sentence::Rmc(r) = parse_sentence(&south_west).unwrap() else {
            panic!("not an RMC")
        };
        let p = r.position.unwrap();
        assert!(p.lat < -33.8 && p.lon < -118.3, "{p:?}");
        assert_eq!(r.date.unwrap().year, 1999);
        assert_eq!(r.time.unwrap().to_string(), "00:00:00.250");
    }

    #[test]
    fn no_fix_sentences_decode_but_are_not_fixes() {
        let gga = with_checksum("GPGGA,120000,,,,,0,00,,,M,,M,,");
        let Sentence::Gga(g) = parse_sentence(&gga).unwrap() else {
            panic!()
        };
        assert!(!g.has_fix() && g.position.is_none());
        let rmc = with_checksum("GPRMC,125106,V,3854.5087,N,07726.4523,W,0.0,0.0,241011,10.5,W,S");
        let Sentence::Rmc(r) = parse_sentence(&rmc).unwrap() else {
            panic!()
        };
        assert!(!r.has_fix());
        let sim = with_checksum("GPGGA,125106,3854.5087,N,07726.4523,W,8,10,2.0,268.8,M,-33.9,M,,");
        let Sentence::Gga(g) = parse_sentence(&sim).unwrap() else {
            panic!()
        };
        assert!(g.has_fix() && !g.is_navigation_fix(), "simulator mode");
    }

    #[test]
    fn checksums_are_required_and_checked() {
        let cases = [
            (GGA.replace("*43", "*44"), Refusal::Checksum),
            (GGA.replace("*43", ""), Refusal::NoChecksum),
            (GGA.replace("*43", "*4"), Refusal::NoChecksum),
            (GGA.replace("*43", "*4G"), Refusal::NoChecksum),
            ("GPGGA,1*00".to_string(), Refusal::Malformed),
        ];
        for (line, reason) in cases {
            assert_eq!(parse_sentence(&line).unwrap_err().reason, reason, "{line}");
        }
        // Lower-case hex is still hex.
        assert!(verify("$PGRME,1.7,M,2.4,M,3.0,M*2d").is_ok());
    }

    #[test]
    fn sentences_over_82_characters_are_refused() {
        let long = with_checksum(&format!("GPGGA,{}", "1".repeat(74)));
        assert_eq!(long.len(), 84);
        assert_eq!(parse_sentence(&long).unwrap_err().reason, Refusal::TooLong);
        let edge = with_checksum(&format!("GPXXX,{}", "1".repeat(70)));
        assert_eq!(edge.len() + 2, MAX_SENTENCE_LEN);
        assert!(matches!(parse_sentence(&edge), Ok(Sentence::Other { .. })));
    }

    #[test]
    fn values_out_of_range_or_malformed_are_refused_by_name() {
        let cases = [
            (
                "GPGGA,093802,9113.1439,N,02100.6511,E,1,10,0.9,137.2,M,,M,,",
                Refusal::OutOfRange,
                "latitude",
            ),
            (
                "GPGGA,093802,5263.1439,N,02100.6511,E,1,10,0.9,137.2,M,,M,,",
                Refusal::OutOfRange,
                "minutes",
            ),
            (
                "GPGGA,093802,5213.1439,X,02100.6511,E,1,10,0.9,137.2,M,,M,,",
                Refusal::Malformed,
                "latitude",
            ),
            (
                "GPGGA,253802,5213.1439,N,02100.6511,E,1,10,0.9,137.2,M,,M,,",
                Refusal::OutOfRange,
                "time",
            ),
            (
                "GPGGA,093802,5213.1439,N,02100.6511,E,1,10,0.9,1e5,M,,M,,",
                Refusal::Malformed,
                "altitude",
            ),
            (
                "GPGGA,093802,5213.1439,N,02100.6511,E,1,10,inf,1,M,,M,,",
                Refusal::Malformed,
                "HDOP",
            ),
            (
                "GPGGA,093802,,,,,1,10,0.9,137.2,M,,M,,",
                Refusal::Malformed,
                "without a position",
            ),
            ("GPGGA,093802,5213.1439,N", Refusal::Malformed, "fields"),
            (
                "GPRMC,093802,X,5213.1439,N,02100.6511,E,0,0,160305,,",
                Refusal::Malformed,
                "status",
            ),
            (
                "GPRMC,093802,A,5213.1439,N,02100.6511,E,0,0,310205,,",
                Refusal::OutOfRange,
                "date",
            ),
            (
                "gpgga,093802,5213.1439,N,02100.6511,E,1,10,0.9,137.2,M,,M,,",
                Refusal::Malformed,
                "address",
            ),
        ];
        for (body, reason, word) in cases {
            let e = parse_sentence(&with_checksum(body)).unwrap_err();
            assert_eq!(e.reason, reason, "{body}: {e}");
            assert!(e.message.contains(word), "{body}: {e}");
        }
    }

    #[test]
    fn pgrme_and_other_sentences() {
        let Sentence::Pgrme(e) = parse_sentence("$PGRME,1.7,M,2.4,M,3.0,M*2D").unwrap() else {
            panic!()
        };
        assert_eq!(e.horizontal_m, Some(1.7));
        let Sentence::Pgrme(e) = parse_sentence("$PGRME,,M,,M,,M*00").unwrap() else {
            panic!()
        };
        assert_eq!(e.horizontal_m, None);
        assert_eq!(
            parse_sentence("$PGRMM,WGS 84*06").unwrap(),
            Sentence::Other {
                address: "PGRMM".into()
            }
        );
        assert!(matches!(
            parse_sentence(&with_checksum(
                "GNGGA,093802,5213.1439,N,02100.6511,E,1,10,0.9,137.2,M,,M,,"
            )),
            Ok(Sentence::Gga(_))
        ));
    }

    #[test]
    fn dates_roll_over() {
        let d = Date {
            year: 2008,
            month: 2,
            day: 28,
        };
        assert_eq!(d.next().to_string(), "2008-02-29");
        assert_eq!(d.next().next().to_string(), "2008-03-01");
        let nye = Date {
            year: 1999,
            month: 12,
            day: 31,
        };
        assert_eq!(nye.next().to_string(), "2000-01-01");
    }
}
