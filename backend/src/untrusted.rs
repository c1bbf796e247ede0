//! The parsers of untrusted input, each as one plain function of bytes:
//! what the server runs on a request body, a viewer's WebSocket message or
//! the bytes off a serial line. The fuzz targets (`fuzz/`) call these, and
//! the stable test suite replays the fuzz corpora through them
//! (`backend/tests/suite/fuzz_corpus.rs`), so a crash the fuzzer once found
//! stays a test on every machine.
//!
//! Each function returns whether the input was accepted. Where the accepted
//! value has a property the rest of the program relies on (a fix on the
//! globe, a map that reads back as written), it is checked here with an
//! assertion, so the fuzzer reports a break of it as a crash.

use crate::api::error::ApiError;
use crate::api::{calibration, map_edit, ws};
use axum::response::Response;
use rover::devices::{BeaconReport, GpsFix};
use rover::drivers::nmea_gps::NmeaGps;
use rover::drivers::xstream_beacon::XStreamBeacon;
use rover::drivers::{LinkStats, Turn};
use rover::geo::LatLon;
use rover::planner::Map;
use rover::vision::{Calibration, VisionConfig};
use std::io::Cursor;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What the server made of one input.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    Accepted,
    /// Refused, with what the client would be told.
    Refused(String),
}

impl Verdict {
    pub fn is_accepted(&self) -> bool {
        matches!(self, Verdict::Accepted)
    }
}

fn api_refusal(e: ApiError) -> Verdict {
    let field = e.field.map(|f| format!(" ({f})")).unwrap_or_default();
    Verdict::Refused(format!(
        "{} {}: {}{field}",
        e.status.as_u16(),
        e.code,
        e.message
    ))
}

fn response_refusal(r: Response) -> Verdict {
    Verdict::Refused(format!("HTTP {}", r.status().as_u16()))
}

fn on_globe(p: LatLon, what: &str) {
    assert!(
        p.lat.is_finite() && p.lon.is_finite() && p.lat.abs() <= 90.0 && p.lon.abs() <= 180.0,
        "{what} accepted off the globe: {p:?}"
    );
}

/// Splits `bytes` into the reads a serial port might return: the first
/// byte chooses the read size, so the fuzzer explores line ends falling
/// anywhere in a read.
fn reads(bytes: &[u8]) -> impl Iterator<Item = &[u8]> {
    let size = bytes.first().map_or(1, |b| usize::from(b % 16) + 1);
    bytes.get(1..).unwrap_or_default().chunks(size)
}

/// Bytes off the GPS's serial line, through the NMEA driver.
pub fn gps_bytes(bytes: &[u8]) -> Verdict {
    let stats = Arc::new(LinkStats::default());
    let mut gps = NmeaGps::new(Cursor::new(Vec::new()), stats, Duration::from_secs(1));
    let now = Instant::now();
    let mut fixes = 0;
    for read in reads(bytes) {
        if let Turn::Reading { value, .. } = gps.absorb(read, now) {
            let GpsFix {
                position,
                alt_m,
                hdop,
                ..
            } = value;
            on_globe(position, "GPS fix");
            assert!(alt_m.is_finite() && hdop.is_finite(), "GPS fix {value:?}");
            fixes += 1;
        }
    }
    if fixes > 0 {
        Verdict::Accepted
    } else {
        Verdict::Refused("no fix".into())
    }
}

/// Bytes off the CanSat radio, through the XStream beacon driver.
pub fn beacon_bytes(bytes: &[u8]) -> Verdict {
    let stats = Arc::new(LinkStats::default());
    let mut beacon = XStreamBeacon::new(Cursor::new(Vec::new()), stats, None);
    let now = Instant::now();
    let mut reports = 0;
    for read in reads(bytes) {
        if let Turn::Reading { value, .. } = beacon.absorb(read, now) {
            let BeaconReport {
                position, alt_m, ..
            } = value;
            on_globe(position, "beacon report");
            assert!(alt_m.is_finite(), "beacon report {value:?}");
            reports += 1;
        }
    }
    if reports > 0 {
        Verdict::Accepted
    } else {
        Verdict::Refused("no report".into())
    }
}

/// A map file (`maps/*.json`) as the controller and the server load it.
/// An accepted map must write and read back to the same cells.
pub fn map_file(bytes: &[u8]) -> Verdict {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return Verdict::Refused("not UTF-8".into());
    };
    match Map::from_json(text, "fuzz.json") {
        Ok(map) => {
            let again = Map::from_json(&map.to_json(), "written.json")
                .unwrap_or_else(|e| panic!("an accepted map does not read back: {e}"));
            assert_eq!(map.grid.to_bytes(), again.grid.to_bytes(), "cells changed");
            Verdict::Accepted
        }
        Err(e) => Verdict::Refused(e.to_string()),
    }
}

/// The Map Tool's body for `POST /api/maps/preview` and `PUT /api/maps/{name}`.
pub fn map_body(bytes: &[u8]) -> Verdict {
    match map_edit::build_body("fuzz", bytes) {
        Ok((map, _warnings)) => {
            assert!(map.grid.blocked_count() <= map.grid.len());
            let cells = u64::from(map.grid.width()) * u64::from(map.grid.height());
            assert_eq!(cells, map.grid.len() as u64, "grid size");
            Verdict::Accepted
        }
        Err(r) => response_refusal(r),
    }
}

/// A GeoJSON or QGroundControl `.plan` file for `POST /api/maps/import`
/// (the format guessed from the content, as the server does).
pub fn import_file(bytes: &[u8]) -> Verdict {
    match map_edit::import_file(None, bytes) {
        Ok(_) => Verdict::Accepted,
        Err(e) => api_refusal(e),
    }
}

/// A calibration profile body for `PUT /api/calibration/profiles/{name}`.
/// An accepted profile must save and load back unchanged.
pub fn calibration_body(bytes: &[u8]) -> Verdict {
    match calibration::parse_profile(bytes, &VisionConfig::default()) {
        Ok(cal) => {
            let again = Calibration::from_toml(&cal.to_toml())
                .unwrap_or_else(|e| panic!("an accepted profile does not load back: {e}"));
            assert_eq!(cal, again, "the profile changed on its way through TOML");
            Verdict::Accepted
        }
        Err(e) => api_refusal(e),
    }
}

/// A viewer's WebSocket message (`/api/ws`). Longer messages than
/// `ws::MAX_CLIENT_MESSAGE` never reach the parser: the socket refuses them.
pub fn ws_message(bytes: &[u8]) -> Verdict {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return Verdict::Refused("not UTF-8 (not a text message)".into());
    };
    if text.len() > ws::MAX_CLIENT_MESSAGE {
        return Verdict::Refused("longer than the socket takes".into());
    }
    match ws::parse_client_message(text) {
        Ok(_) => Verdict::Accepted,
        Err(e) => Verdict::Refused(e),
    }
}

/// One parser of untrusted bytes.
pub type Target = fn(&[u8]) -> Verdict;

/// Every target by the name of its fuzz target and corpus folder.
pub const TARGETS: &[(&str, Target)] = &[
    ("gps_bytes", gps_bytes),
    ("beacon_bytes", beacon_bytes),
    ("map_file", map_file),
    ("map_body", map_body),
    ("import_file", import_file),
    ("calibration_body", calibration_body),
    ("ws_message", ws_message),
];
