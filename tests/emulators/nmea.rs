//! Writing NMEA 0183 sentences as a receiver does (docs/devices.md):
//! `$BODY*hh\r\n`, `hh` the XOR of the bytes between `$` and `*`; GGA,
//! RMC and Garmin's PGRME from a fix; positions as degrees and decimal
//! minutes; UTC time and date from the wall clock. The compass board uses
//! the same checksum for its own lines.

use rover::devices::GpsFix;
use std::time::{SystemTime, UNIX_EPOCH};

/// XOR of every byte.
pub fn checksum(body: &[u8]) -> u8 {
    body.iter().fold(0, |a, b| a ^ b)
}

/// `$body*hh\r\n`.
pub fn sentence(body: &str) -> String {
    format!("${body}*{:02X}\r\n", checksum(body.as_bytes()))
}

/// A UTC instant split as NMEA wants it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UtcTime {
    pub year: i64,
    pub month: u32,
    pub day: u32,
    pub hour: u32,
    pub minute: u32,
    /// Seconds with their fraction.
    pub second: f64,
}

impl UtcTime {
    pub fn now() -> Self {
        let secs = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64());
        Self::from_unix(secs)
    }

    /// From seconds since 1970-01-01T00:00:00Z (civil calendar, leap
    /// seconds ignored, as GPS receivers report UTC).
    pub fn from_unix(secs: f64) -> Self {
        let days = (secs / 86_400.0).floor() as i64;
        let in_day = secs - days as f64 * 86_400.0;
        // Days to a civil date: eras of 400 years of 146097 days.
        let z = days + 719_468;
        let era = z.div_euclid(146_097);
        let doe = z.rem_euclid(146_097);
        let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
        let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
        let mp = (5 * doy + 2) / 153;
        let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
        let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
        let year = yoe + era * 400 + i64::from(month <= 2);
        let hour = (in_day / 3600.0).floor() as u32;
        let minute = ((in_day - f64::from(hour) * 3600.0) / 60.0).floor() as u32;
        let second = in_day - f64::from(hour) * 3600.0 - f64::from(minute) * 60.0;
        Self {
            year,
            month,
            day,
            hour,
            minute,
            second,
        }
    }

    /// `hhmmss.ss`.
    pub fn hhmmss(&self) -> String {
        // Hundredths, floored so 59.999 never prints as 60.00.
        let centis = (self.second * 100.0).floor().min(5999.0) as u32;
        format!(
            "{:02}{:02}{:02}.{:02}",
            self.hour,
            self.minute,
            centis / 100,
            centis % 100
        )
    }

    /// `HH:MM:SS` (the beacon's CSV line).
    pub fn colon_hms(&self) -> String {
        format!(
            "{:02}:{:02}:{:02}",
            self.hour,
            self.minute,
            self.second.floor().min(59.0) as u32
        )
    }

    /// `ddmmyy`.
    pub fn ddmmyy(&self) -> String {
        format!(
            "{:02}{:02}{:02}",
            self.day,
            self.month,
            self.year.rem_euclid(100)
        )
    }
}

/// Degrees as `(d)ddmm.mmmmm` with its hemisphere letter. `deg_digits` is
/// 2 for latitude, 3 for longitude.
fn angle(value: f64, deg_digits: usize, pos: char, neg: char) -> (String, char) {
    // Work in 1e-5 minutes so rounding carries into the degrees.
    let units = (value.abs() * 60.0 * 1e5).round() as u64;
    let per_deg = 60 * 100_000;
    let deg = units / per_deg;
    let rem = units % per_deg;
    let text = format!(
        "{deg:0deg_digits$}{:02}.{:05}",
        rem / 100_000,
        rem % 100_000
    );
    (text, if value < 0.0 { neg } else { pos })
}

pub fn lat_field(lat: f64) -> String {
    let (t, h) = angle(lat, 2, 'N', 'S');
    format!("{t},{h}")
}

pub fn lon_field(lon: f64) -> String {
    let (t, h) = angle(lon, 3, 'E', 'W');
    format!("{t},{h}")
}

/// GGA: position, fix quality, satellites, HDOP, altitude above mean sea
/// level. Without a fix, quality 0 and empty position fields.
pub fn gga(talker: &str, time: &UtcTime, fix: Option<&GpsFix>) -> String {
    let body = match fix {
        Some(f) => format!(
            "{talker}GGA,{},{},{},{},{:02},{:.1},{:.1},M,0.0,M,,",
            time.hhmmss(),
            lat_field(f.position.lat),
            lon_field(f.position.lon),
            f.quality,
            f.sats,
            f.hdop,
            f.alt_m
        ),
        None => format!("{talker}GGA,{},,,,,0,00,99.9,,M,,M,,", time.hhmmss()),
    };
    sentence(&body)
}

/// RMC: status `A` with position, speed over ground (knots), course (true
/// degrees) and date; status `V` with empty fields without a fix.
pub fn rmc(
    talker: &str,
    time: &UtcTime,
    fix: Option<&GpsFix>,
    speed_mps: f64,
    course_deg: f64,
) -> String {
    let body = match fix {
        Some(f) => format!(
            "{talker}RMC,{},A,{},{},{:.1},{:.1},{},,,A",
            time.hhmmss(),
            lat_field(f.position.lat),
            lon_field(f.position.lon),
            speed_mps / 0.514_444,
            course_deg.rem_euclid(360.0),
            time.ddmmyy()
        ),
        None => format!(
            "{talker}RMC,{},V,,,,,,,{},,,N",
            time.hhmmss(),
            time.ddmmyy()
        ),
    };
    sentence(&body)
}

/// Garmin's estimated position errors: horizontal, vertical, overall (m).
pub fn pgrme(hpe_m: f64, vpe_m: f64) -> String {
    let epe = hpe_m.hypot(vpe_m);
    sentence(&format!("PGRME,{hpe_m:.1},M,{vpe_m:.1},M,{epe:.1},M"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rover::geo::LatLon;

    #[test]
    fn checksums_match_a_real_receivers_sentences() {
        // From the GPSD project's Garmin 17N capture (tests/data/nmea).
        assert_eq!(
            sentence("PGRME,1.7,M,2.4,M,3.0,M"),
            "$PGRME,1.7,M,2.4,M,3.0,M*2D\r\n"
        );
        assert_eq!(
            sentence("GPGGA,093802,5213.1439,N,02100.6511,E,2,10,0.9,137.2,M,36.2,M,,"),
            "$GPGGA,093802,5213.1439,N,02100.6511,E,2,10,0.9,137.2,M,36.2,M,,*43\r\n"
        );
    }

    #[test]
    fn angles_are_degrees_and_decimal_minutes_with_carry() {
        assert_eq!(lat_field(52.219065), "5213.14390,N");
        assert_eq!(lon_field(21.010851667), "02100.65110,E");
        assert_eq!(lon_field(-119.973), "11958.38000,W");
        assert_eq!(lat_field(-0.5), "0030.00000,S");
        // 59.999999 minutes rounds up into the next degree.
        assert_eq!(lat_field(39.999_999_99), "4000.00000,N");
    }

    #[test]
    fn utc_dates_come_out_of_the_civil_calendar() {
        // 2007-05-26T18:04:31Z and a leap day.
        let t = UtcTime::from_unix(1_180_202_671.25);
        assert_eq!((t.year, t.month, t.day), (2007, 5, 26));
        assert_eq!(t.hhmmss(), "180431.25");
        assert_eq!(t.colon_hms(), "18:04:31");
        assert_eq!(t.ddmmyy(), "260507");
        let leap = UtcTime::from_unix(951_782_400.0);
        assert_eq!((leap.year, leap.month, leap.day), (2000, 2, 29));
    }

    #[test]
    fn gga_and_rmc_carry_the_fix_or_say_there_is_none() {
        let t = UtcTime::from_unix(1_180_202_671.0);
        let fix = GpsFix {
            position: LatLon::new(39.7905, -119.973),
            alt_m: 1230.4,
            quality: 1,
            sats: 8,
            hdop: 1.2,
        };
        let g = gga("GP", &t, Some(&fix));
        assert!(
            g.starts_with("$GPGGA,180431.00,3947.43000,N,11958.38000,W,1,08,1.2,1230.4,M,"),
            "{g}"
        );
        assert!(g.len() <= 82 + 2, "{} bytes", g.len());
        let r = rmc("GP", &t, Some(&fix), 2.0, -90.0);
        assert!(
            r.starts_with("$GPRMC,180431.00,A,3947.43000,N,11958.38000,W,3.9,270.0,260507,"),
            "{r}"
        );
        let none = gga("GP", &t, None);
        assert!(none.starts_with("$GPGGA,180431.00,,,,,0,"), "{none}");
        assert!(rmc("GP", &t, None, 0.0, 0.0).contains(",V,"));
        for s in [g, r, none] {
            let star = s.find('*').expect("checksum");
            let sum = u8::from_str_radix(&s[star + 1..star + 3], 16).expect("hex");
            assert_eq!(sum, checksum(&s.as_bytes()[1..star]), "{s}");
            assert!(s.ends_with("\r\n"));
        }
    }
}
