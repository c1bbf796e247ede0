//! Geometry shared by every layer: UTM <-> lat/lon (the `utm` crate, wrapped
//! once here), points in the mission's UTM frame, trajectory vectors and the
//! one conversion between compass bearings and internal headings.
//!
//! Internal frame: x = easting, y = northing (metres); headings in radians,
//! 0 = East, counter-clockwise positive (the thesis's convention).

use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// A latitude/longitude pair in degrees (WGS84).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LatLon {
    pub lat: f64,
    pub lon: f64,
}

impl LatLon {
    pub const fn new(lat: f64, lon: f64) -> Self {
        Self { lat, lon }
    }

    /// Parses `"LAT,LON"` as given on command lines.
    pub fn parse(text: &str) -> Result<Self, GeoError> {
        let bad = || GeoError::BadLatLon(text.to_string());
        let (lat, lon) = text.split_once(',').ok_or_else(bad)?;
        let lat: f64 = lat.trim().parse().map_err(|_| bad())?;
        let lon: f64 = lon.trim().parse().map_err(|_| bad())?;
        let p = Self { lat, lon };
        p.validate()?;
        Ok(p)
    }

    /// Refuses coordinates outside what UTM covers or that are not finite.
    pub fn validate(&self) -> Result<(), GeoError> {
        if !self.lat.is_finite() || !self.lon.is_finite() {
            return Err(GeoError::OutOfRange(*self));
        }
        if !(-80.0..=84.0).contains(&self.lat) || !(-180.0..=180.0).contains(&self.lon) {
            return Err(GeoError::OutOfRange(*self));
        }
        Ok(())
    }
}

/// A point in the mission's UTM frame (metres).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
}

impl Point {
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    pub fn distance(self, other: Point) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// Heading (radians, 0 = East, CCW) of the direction from `self` to `other`.
    pub fn heading_to(self, other: Point) -> f64 {
        (other.y - self.y).atan2(other.x - self.x)
    }

    pub fn offset(self, heading: f64, distance: f64) -> Point {
        Point::new(
            self.x + distance * heading.cos(),
            self.y + distance * heading.sin(),
        )
    }
}

/// A UTM zone: number 1-60 and latitude band letter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct UtmZone {
    pub number: u8,
    pub letter: char,
}

impl UtmZone {
    /// The zone a lat/lon falls in.
    pub fn of(p: LatLon) -> Result<Self, GeoError> {
        p.validate()?;
        let letter = utm::lat_to_zone_letter(p.lat).ok_or(GeoError::OutOfRange(p))?;
        Ok(Self {
            number: utm::lat_lon_to_zone_number(p.lat, p.lon),
            letter,
        })
    }

    /// Checks a zone read from a file.
    pub fn validate(&self) -> Result<(), GeoError> {
        let letters = "CDEFGHJKLMNPQRSTUVWX";
        if !(1..=60).contains(&self.number) || !letters.contains(self.letter) {
            return Err(GeoError::BadZone(self.number, self.letter));
        }
        Ok(())
    }

    /// Lat/lon -> this zone's easting/northing. Points just outside the zone
    /// still convert (the projection extends past its edge), which is what a
    /// mission near a zone boundary needs: one frame for everything.
    pub fn to_point(&self, p: LatLon) -> Result<Point, GeoError> {
        p.validate()?;
        // The crate's formula divides by zero-like terms at exactly 0.0.
        let lat = if p.lat == 0.0 { 1e-12 } else { p.lat };
        // `utm` returns (northing, easting, convergence): northing first.
        let (northing, easting, _) = utm::to_utm_wgs84(lat, p.lon, self.number);
        let northing = if self.is_southern() && lat > 0.0 {
            northing + 10_000_000.0
        } else if !self.is_southern() && lat < 0.0 {
            northing - 10_000_000.0
        } else {
            northing
        };
        Ok(Point::new(easting, northing))
    }

    /// Easting/northing in this zone -> lat/lon. The crate's inverse series is
    /// off by ~0.2 m away from the central meridian, so we refine it with a
    /// few Newton steps against the (accurate) forward projection.
    pub fn to_lat_lon(&self, p: Point) -> Result<LatLon, GeoError> {
        if !p.x.is_finite() || !p.y.is_finite() {
            return Err(GeoError::BadPoint(p));
        }
        let (lat, lon) = utm::wsg84_utm_to_lat_lon(p.x, p.y, self.number, self.letter)
            .map_err(|_| GeoError::BadPoint(p))?;
        let mut guess = LatLon::new(lat, lon);
        for _ in 0..4 {
            let fwd = self.to_point(guess)?;
            let (dx, dy) = (p.x - fwd.x, p.y - fwd.y);
            if dx.abs() < 1e-6 && dy.abs() < 1e-6 {
                break;
            }
            // Local Jacobian by finite differences (metres per degree).
            let h = 1e-6;
            let e_lat = self.to_point(LatLon::new(guess.lat + h, guess.lon))?;
            let e_lon = self.to_point(LatLon::new(guess.lat, guess.lon + h))?;
            let (a, b) = ((e_lat.x - fwd.x) / h, (e_lon.x - fwd.x) / h);
            let (c, d) = ((e_lat.y - fwd.y) / h, (e_lon.y - fwd.y) / h);
            let det = a * d - b * c;
            if det.abs() < 1e-12 {
                break;
            }
            guess.lat += (d * dx - b * dy) / det;
            guess.lon += (-c * dx + a * dy) / det;
        }
        Ok(guess)
    }

    fn is_southern(&self) -> bool {
        self.letter < 'N'
    }
}

/// Errors of coordinate handling; each names the offending value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeoError {
    #[error("latitude/longitude out of range: {0:?} (latitude -80..84, longitude -180..180)")]
    OutOfRange(LatLon),
    #[error("not a LAT,LON pair: {0:?}")]
    BadLatLon(String),
    #[error("invalid UTM zone {0}{1}")]
    BadZone(u8, char),
    #[error("UTM coordinates out of range: {0:?}")]
    BadPoint(Point),
}

/// Wraps an angle into (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let mut r = a.rem_euclid(TAU);
    if r > PI {
        r -= TAU;
    }
    r
}

/// Compass bearing (degrees, 0 = North, clockwise) -> internal heading
/// (radians, 0 = East, counter-clockwise). The only place this happens.
pub fn bearing_deg_to_heading(bearing_deg: f64) -> f64 {
    wrap_angle((90.0 - bearing_deg).to_radians())
}

/// Internal heading -> compass bearing in [0, 360).
pub fn heading_to_bearing_deg(heading: f64) -> f64 {
    (90.0 - heading.to_degrees()).rem_euclid(360.0)
}

/// A trajectory or any polar vector: magnitude in [-1, 1] for trajectories,
/// direction relative to the rover's heading in radians, left positive.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector2 {
    pub magnitude: f64,
    pub direction: f64,
}

impl Vector2 {
    pub const ZERO: Vector2 = Vector2 {
        magnitude: 0.0,
        direction: 0.0,
    };

    pub const fn new(magnitude: f64, direction: f64) -> Self {
        Self {
            magnitude,
            direction,
        }
    }

    pub fn to_cartesian(self) -> (f64, f64) {
        (
            self.magnitude * self.direction.cos(),
            self.magnitude * self.direction.sin(),
        )
    }

    pub fn from_cartesian(x: f64, y: f64) -> Self {
        Self::new(x.hypot(y), y.atan2(x))
    }

    pub fn is_zero(self) -> bool {
        self.magnitude == 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_point_converts_to_the_documented_utm() {
        let p = LatLon::new(39.6, -119.9);
        let zone = UtmZone::of(p).unwrap();
        assert_eq!(
            zone,
            UtmZone {
                number: 11,
                letter: 'S'
            }
        );
        let u = zone.to_point(p).unwrap();
        assert!((u.y - 4_387_381.318).abs() < 0.01, "northing {}", u.y);
        assert!((u.x - 250_998.402).abs() < 0.01, "easting {}", u.x);
    }

    #[test]
    fn inverse_round_trips_to_a_millimetre_far_from_the_meridian() {
        let zone = UtmZone {
            number: 11,
            letter: 'S',
        };
        for &(lat, lon) in &[(39.6, -119.9), (39.8, -117.0), (45.0, -114.1)] {
            let p = LatLon::new(lat, lon);
            let u = zone.to_point(p).unwrap();
            let back = zone.to_lat_lon(u).unwrap();
            let again = zone.to_point(back).unwrap();
            assert!(
                u.distance(again) < 1e-3,
                "{lat},{lon}: {}",
                u.distance(again)
            );
            assert!((back.lat - lat).abs() < 1e-8 && (back.lon - lon).abs() < 1e-8);
        }
    }

    #[test]
    fn bad_coordinates_are_refused() {
        assert!(LatLon::parse("91,0").is_err());
        assert!(LatLon::parse("abc").is_err());
        assert!(LatLon::parse("39.6,-119.9").is_ok());
        assert!(UtmZone {
            number: 0,
            letter: 'S'
        }
        .validate()
        .is_err());
        assert!(UtmZone {
            number: 11,
            letter: 'I'
        }
        .validate()
        .is_err());
    }

    #[test]
    fn bearings_and_headings_agree() {
        assert!((bearing_deg_to_heading(0.0) - PI / 2.0).abs() < 1e-12);
        assert!((bearing_deg_to_heading(90.0)).abs() < 1e-12);
        assert!((heading_to_bearing_deg(PI) - 270.0).abs() < 1e-9);
        for b in [0.0, 45.0, 181.0, 359.5] {
            assert!((heading_to_bearing_deg(bearing_deg_to_heading(b)) - b).abs() < 1e-9);
        }
    }

    #[test]
    fn wrap_angle_stays_in_half_open_range() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!(wrap_angle(0.1) == 0.1);
    }
}
