//! `--faults thesis`: one of the 2007 failures (thesis chapter 4 and the
//! issue's table) drawn per seed and written into that run's scenario:
//! the compass reset, the wind that carries the CanSat off the map, the
//! camera and the arm lost mid-mission, the canopy lying beside the can,
//! the CanSat landing in a no-go zone, the CanSat falling out of the
//! basket. Which one, when and how big all come from the seed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rover::geo::{bearing_deg_to_heading, Point, UtmZone};
use rover::planner::Map;
use rover::sim::{Fault, FaultDevice, FaultKind, Scenario};

/// The injected failures, in the order they are drawn from.
pub const KINDS: [&str; 7] = [
    "compass_reset",
    "wind_off_map",
    "camera_loss",
    "arm_loss",
    "canopy_beside",
    "cansat_in_zone",
    "cansat_falls_out",
];

/// What was injected into one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Injected {
    pub kind: &'static str,
    pub detail: String,
    /// Whether success is still possible (camera or arm killed, CanSat in
    /// a zone: it is not, and the rover should come back without it).
    pub success_possible: bool,
}

impl Injected {
    pub fn none() -> Injected {
        Injected {
            kind: "none",
            detail: String::new(),
            success_possible: true,
        }
    }

    pub fn expected(&self) -> &'static str {
        if self.success_possible {
            "success"
        } else {
            "returned_without_cansat"
        }
    }

    /// The reason a run that cannot succeed should give for coming back
    /// without the CanSat (the time running out is never it).
    pub fn expected_reason(&self) -> Option<&'static str> {
        match self.kind {
            "camera_loss" => Some("camera_lost"),
            "arm_loss" => Some("arm_lost"),
            "cansat_in_zone" => Some("cansat_unreachable"),
            _ => None,
        }
    }
}

/// The stream the campaign draws faults from; apart from every stream the
/// simulator uses.
const FAULT_STREAM: u64 = 1000;

fn rng_for(seed: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(FAULT_STREAM);
    rng
}

/// Draws this seed's failure and writes it into `s` (already drawn for the
/// seed). `map` gives the no-go cells a CanSat can land in.
pub fn inject(s: &mut Scenario, seed: u64, map: Option<&Map>, zone: UtmZone) -> Injected {
    let mut rng = rng_for(seed);
    let kind = KINDS[rng.random_range(0..KINDS.len())];
    let fault = |device: FaultDevice, at_s: f64, kind: FaultKind, value_deg: Option<f64>| Fault {
        device,
        at_s,
        duration_s: None,
        kind,
        value_deg,
    };
    let (detail, possible) = match kind {
        "compass_reset" => {
            // A quarter of them before the start, as in the thesis.
            let at = if rng.random_bool(0.25) {
                0.0
            } else {
                rng.random_range(60.0..900.0)
            };
            let size =
                rng.random_range(45.0..180.0) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            s.faults
                .push(fault(FaultDevice::Compass, at, FaultKind::Bias, Some(size)));
            (format!("compass bias {size:.0} deg from {at:.0} s"), true)
        }
        "wind_off_map" => {
            let speed = rng.random_range(6.5..8.5);
            s.wind.speed_mps = speed;
            // The release point stays where it was for the nominal wind:
            // the CanSat drifts kilometres past the landing area.
            s.field.weather = Default::default();
            s.field.pickup.drag_above_mps = 0.0;
            (
                format!("wind {speed:.1} m/s from {:.0} deg", s.wind.from_deg),
                true,
            )
        }
        "camera_loss" => {
            let at = rng.random_range(100.0..500.0);
            s.faults
                .push(fault(FaultDevice::Camera, at, FaultKind::Error, None));
            (format!("camera lost at {at:.0} s"), false)
        }
        "arm_loss" => {
            let at = rng.random_range(0.0..500.0);
            s.faults
                .push(fault(FaultDevice::Arm, at, FaultKind::Error, None));
            (format!("arm lost at {at:.0} s"), false)
        }
        "canopy_beside" => {
            let d = rng.random_range(1.5..3.0);
            let bearing =
                (s.wind.from_deg + 180.0 + rng.random_range(-30.0..30.0)).rem_euclid(360.0);
            s.camera_options.chute_offset_m = d;
            s.camera_options.chute_offset_bearing_deg = bearing;
            (
                format!("canopy {d:.1} m from the can at {bearing:.0} deg"),
                true,
            )
        }
        "cansat_in_zone" => match zone_landing(s, &mut rng, map, zone) {
            Some(detail) => (detail, false),
            None => ("no map: no zone to land in".into(), true),
        },
        _ => {
            let after = rng.random_range(20.0..90.0);
            s.drop.after_pickup_s = Some(after);
            s.drop.times = 1;
            (format!("falls out {after:.0} s after the pickup"), true)
        }
    };
    Injected {
        kind,
        detail,
        success_possible: possible,
    }
}

/// Puts the CanSat's landing in a blocked cell: a short, late drop
/// (150 m above the ground, released upwind by its drift) so that the gusts
/// cannot carry it out of the cell.
fn zone_landing(
    s: &mut Scenario,
    rng: &mut ChaCha8Rng,
    map: Option<&Map>,
    zone: UtmZone,
) -> Option<String> {
    let map = map?;
    let g = &map.grid;
    let blocked: Vec<rover::planner::Cell> = (0..g.height())
        .flat_map(|y| (0..g.width()).map(move |x| rover::planner::Cell { x, y }))
        .filter(|c| g.is_blocked(*c))
        .collect();
    if blocked.is_empty() {
        return None;
    }
    let cell = blocked[rng.random_range(0..blocked.len())];
    let target = map.cell_center(cell);
    let alt = 150.0;
    let at = rng.random_range(300.0..600.0);
    let fall = alt / s.cansat.descent_mps;
    let toward = bearing_deg_to_heading(s.wind.from_deg + 180.0);
    let drift = Point::default().offset(toward, s.wind.speed_mps * fall);
    let release = zone
        .to_lat_lon(Point::new(target.x - drift.x, target.y - drift.y))
        .ok()?;
    s.cansat.release_lat = release.lat;
    s.cansat.release_lon = release.lon;
    s.cansat.release_alt_agl_m = alt;
    s.cansat.release_at_s = at;
    // Drawn weather would move the release again; dragging would pull the
    // can out of the zone.
    s.field.weather = Default::default();
    s.field.pickup.drag_above_mps = 0.0;
    // A 30 s fall is shorter than the CanSat's GPS may take to its first
    // fix, and on the ground the can is beyond the beacon's radio range
    // from the start: the rover would never hear of it, which is another
    // failure (a silent beacon), not this one. The can was switched on and
    // had its fix before this drop.
    s.field.beacon.first_fix_s = 0.0;
    Some(format!(
        "cansat lands in no-go cell ({}, {}) at about {:.0} s",
        cell.x,
        cell.y,
        at + fall
    ))
}
