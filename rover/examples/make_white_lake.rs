//! Generates `maps/white_lake.json`, the map of the thesis's final tests
//! (chapter 4, White Lake, NV): a straight no-go line about 0.2 miles
//! (320 m) long that crosses the direct line from the rover's start to the
//! CanSat's landing area perpendicularly near its middle, on 70 m cells
//! (the Map Tool's usual size, thesis 3.2.2.3).
//!
//! `cargo run -p rover --example make_white_lake [OUT]` — writes OUT
//! (default: the repository's `maps/white_lake.json`) and prints a summary
//! and a test plan to stderr. The output depends only on this file.

use rover::geo::{LatLon, Point, UtmZone};
use rover::planner::{plan, Bounds, Map, Zone, ZoneShape};

/// Rover start and flag.
const START: LatLon = LatLon::new(39.7905, -119.9730);
/// Expected CanSat landing area.
const LANDING: LatLon = LatLon::new(39.7975, -119.9660);
const LINE_LENGTH_M: f64 = 320.0;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/../maps/white_lake.json").to_string()
    });
    // About 2.5 km × 2.5 km centred between start and landing area.
    let bounds = Bounds {
        south: 39.7828,
        west: -119.9842,
        north: 39.8052,
        east: -119.9548,
    };
    let zone = UtmZone::of(bounds.center())?;
    let (s, l) = (zone.to_point(START)?, zone.to_point(LANDING)?);
    // The no-go line: centred on the midpoint, perpendicular to start->landing.
    let mid = Point::new((s.x + l.x) / 2.0, (s.y + l.y) / 2.0);
    let across = s.heading_to(l) + std::f64::consts::FRAC_PI_2;
    let half = LINE_LENGTH_M / 2.0;
    let ends = [mid.offset(across, half), mid.offset(across, -half)];
    // Round to ~1 cm so the file is stable and readable.
    let round = |p: LatLon| LatLon::new((p.lat * 1e7).round() / 1e7, (p.lon * 1e7).round() / 1e7);
    let points = ends
        .iter()
        .map(|&p| zone.to_lat_lon(p).map(round))
        .collect::<Result<Vec<_>, _>>()?;
    let zones = vec![Zone {
        name: "no-go line".into(),
        margin_m: 15.0,
        shape: ZoneShape::Line {
            points,
            width_m: 10.0,
        },
    }];
    let map = Map::build("White Lake, NV", zones, bounds, 70.0)?;
    std::fs::write(&out, map.to_json())?;
    eprintln!(
        "wrote {out}: {}x{} cells of {} m, zone {}{}, {} blocked",
        map.grid.width(),
        map.grid.height(),
        map.cell_m,
        map.zone.number,
        map.zone.letter,
        map.grid.blocked_count()
    );
    eprintln!(
        "direct start->landing {:.0} m, crosses no-go: {}",
        s.distance(l),
        map.segment_crosses_blocked(s, l)
    );
    let r = plan(&map, s, l, 100_000)?;
    eprintln!(
        "planned: {} waypoints, {:.0} m (grid {:.0} m), {} expanded",
        r.waypoints.len(),
        r.cost_m,
        r.grid_cost_m,
        r.expanded
    );
    Ok(())
}
