//! Zones -> blocked cells, and building a [`Map`] from zones and bounds.
//!
//! The rule is conservative: a cell is blocked when any part of the zone,
//! grown by its margin, touches the cell's square (boundary contact counts).
//! Lines are grown by half their width plus the margin, circles by the
//! margin. The geometry is done in the map's UTM frame (in cell units), so a
//! 15 m margin is 15 m on the ground. The result depends only on the inputs:
//! the same zones always give the same bits.

use super::grid::{Cell, Grid};
use super::map_file::{
    grid_extent, Bounds, Map, MapError, Zone, ZoneShape, CELL_M_RANGE, MAX_CELLS,
};
use crate::geo::{LatLon, Point, UtmZone};

type P = (f64, f64);

/// Slack (cells) so that contact exactly at the grown boundary is kept
/// despite rounding.
const EPS: f64 = 1e-9;

fn sub(a: P, b: P) -> P {
    (a.0 - b.0, a.1 - b.1)
}

fn dot(a: P, b: P) -> f64 {
    a.0 * b.0 + a.1 * b.1
}

/// Distance from point `p` to segment `a`–`b`.
fn dist_point_segment(p: P, a: P, b: P) -> f64 {
    let ab = sub(b, a);
    let len2 = dot(ab, ab);
    let t = if len2 > 0.0 {
        (dot(sub(p, a), ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = (a.0 + t * ab.0, a.1 + t * ab.1);
    (p.0 - q.0).hypot(p.1 - q.1)
}

/// Distance from point `p` to the unit square of cell `(x, y)` (0 inside).
fn dist_point_square(p: P, x: f64, y: f64) -> f64 {
    let dx = (x - p.0).max(p.0 - (x + 1.0)).max(0.0);
    let dy = (y - p.1).max(p.1 - (y + 1.0)).max(0.0);
    dx.hypot(dy)
}

/// Does segment `a`–`b` meet the closed unit square of cell `(x, y)`?
/// Liang–Barsky clipping.
fn segment_meets_square(a: P, b: P, x: f64, y: f64) -> bool {
    let d = sub(b, a);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-d.0, a.0 - x),
        (d.0, x + 1.0 - a.0),
        (-d.1, a.1 - y),
        (d.1, y + 1.0 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    t0 <= t1
}

/// Distance between segment `a`–`b` and the square of cell `(x, y)`: zero if
/// they meet, else the smallest vertex-to-other-shape distance (for two
/// disjoint convex shapes the minimum is at a vertex of one of them).
fn dist_segment_square(a: P, b: P, x: f64, y: f64) -> f64 {
    if segment_meets_square(a, b, x, y) {
        return 0.0;
    }
    let mut d = dist_point_square(a, x, y).min(dist_point_square(b, x, y));
    for c in [(x, y), (x + 1.0, y), (x, y + 1.0), (x + 1.0, y + 1.0)] {
        d = d.min(dist_point_segment(c, a, b));
    }
    d
}

/// Even-odd point-in-polygon over all rings (holes subtract).
fn inside_rings(p: P, rings: &[Vec<P>]) -> bool {
    let mut inside = false;
    for ring in rings {
        let n = ring.len();
        for i in 0..n {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            if (a.1 > p.1) != (b.1 > p.1) {
                let x = a.0 + (p.1 - a.1) / (b.1 - a.1) * (b.0 - a.0);
                if p.0 < x {
                    inside = !inside;
                }
            }
        }
    }
    inside
}

/// Marks the cells a zone blocks. `to_cells` converts lat/lon into the
/// map's continuous cell coordinates; `cell_m` converts metres to cells.
/// Returns how many cells the zone touched (blocked or already blocked).
pub fn rasterize_zone(
    grid: &mut Grid,
    zone: &Zone,
    cell_m: f64,
    to_cells: impl Fn(LatLon) -> Result<P, String>,
) -> Result<usize, String> {
    let margin = zone.margin_m / cell_m;
    // Geometry in cell units; `grow` is how far the zone reaches past it.
    let (pts, grow): (Vec<Vec<P>>, f64) = match &zone.shape {
        ZoneShape::Polygon { rings } => (
            rings
                .iter()
                .map(|r| {
                    r.iter()
                        .map(|&p| to_cells(p))
                        .collect::<Result<Vec<_>, _>>()
                })
                .collect::<Result<Vec<_>, _>>()?,
            margin,
        ),
        ZoneShape::Line { points, width_m } => (
            vec![points
                .iter()
                .map(|&p| to_cells(p))
                .collect::<Result<Vec<_>, _>>()?],
            width_m / 2.0 / cell_m + margin,
        ),
        ZoneShape::Circle { center, radius_m } => {
            (vec![vec![to_cells(*center)?]], radius_m / cell_m + margin)
        }
    };
    let all = pts.iter().flatten();
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in all {
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite()) {
        return Ok(0);
    }
    // Candidate cells: the bounding box grown by the reach, clamped to the grid.
    let clamp_x = |v: f64| v.clamp(0.0, f64::from(grid.width())) as u32;
    let clamp_y = |v: f64| v.clamp(0.0, f64::from(grid.height())) as u32;
    let (cx0, cx1) = (
        clamp_x((x0 - grow).floor() - 1.0),
        clamp_x((x1 + grow).floor() + 1.0),
    );
    let (cy0, cy1) = (
        clamp_y((y0 - grow).floor() - 1.0),
        clamp_y((y1 + grow).floor() + 1.0),
    );
    let limit = grow + EPS;
    let mut touched = 0;
    for cy in cy0..cy1.min(grid.height()) {
        for cx in cx0..cx1.min(grid.width()) {
            let (x, y) = (f64::from(cx), f64::from(cy));
            let hit = match &zone.shape {
                ZoneShape::Circle { .. } => dist_point_square(pts[0][0], x, y) <= limit,
                ZoneShape::Line { .. } => {
                    let line = &pts[0];
                    if line.len() == 1 {
                        dist_point_square(line[0], x, y) <= limit
                    } else {
                        line.windows(2)
                            .any(|s| dist_segment_square(s[0], s[1], x, y) <= limit)
                    }
                }
                ZoneShape::Polygon { .. } => {
                    inside_rings((x + 0.5, y + 0.5), &pts)
                        || pts.iter().any(|ring| {
                            let n = ring.len();
                            (0..n).any(|i| {
                                dist_segment_square(ring[i], ring[(i + 1) % n], x, y) <= limit
                            })
                        })
                }
            };
            if hit {
                grid.set_blocked(Cell::new(cx, cy), true);
                touched += 1;
            }
        }
    }
    Ok(touched)
}

/// Checks a zone's numbers before rasterising (the file reader does the
/// same; this guards zones built in code or sent by the Map Tool).
fn check_zone(z: &Zone, i: usize) -> Result<(), (String, String)> {
    let at = format!("zones[{i}]");
    let ok_m = |v: f64| v.is_finite() && (0.0..=100_000.0).contains(&v);
    if !ok_m(z.margin_m) {
        return Err((
            format!("{at}.margin_m"),
            format!("{} m is not in 0..100 km", z.margin_m),
        ));
    }
    let (pts, extra): (Vec<LatLon>, Option<(&str, f64)>) = match &z.shape {
        ZoneShape::Polygon { rings } => {
            if rings.is_empty() || rings.iter().any(|r| r.len() < 3) {
                return Err((at, "a polygon needs rings of at least 3 points".into()));
            }
            (rings.iter().flatten().copied().collect(), None)
        }
        ZoneShape::Line { points, width_m } => {
            if points.len() < 2 {
                return Err((at, "a line needs at least 2 points".into()));
            }
            (points.clone(), Some(("width_m", *width_m)))
        }
        ZoneShape::Circle { center, radius_m } => (vec![*center], Some(("radius_m", *radius_m))),
    };
    if let Some((name, v)) = extra {
        if !(ok_m(v) && v > 0.0) {
            return Err((
                format!("{at}.{name}"),
                format!("{v} m is not in (0, 100 km]"),
            ));
        }
    }
    for p in pts {
        p.validate().map_err(|e| (at.clone(), e.to_string()))?;
    }
    Ok(())
}

impl Map {
    /// Builds a map covering `bounds` with `cell_m` cells and the zones
    /// rasterised into it. The UTM zone is the one of the bounds' centre;
    /// bounds whose corners fall in another UTM zone number or hemisphere
    /// are refused (one frame per mission). The new map has version 1.
    pub fn build(
        name: &str,
        zones: Vec<Zone>,
        bounds: Bounds,
        cell_m: f64,
    ) -> Result<Map, MapError> {
        let src = format!("map {name:?}");
        let bad = |field: &str, msg: String| MapError::invalid(&src, field, msg);
        bounds.check().map_err(|m| bad("bounds", m))?;
        if !(cell_m.is_finite() && (CELL_M_RANGE.0..=CELL_M_RANGE.1).contains(&cell_m)) {
            return Err(bad(
                "cell_m",
                format!(
                    "{cell_m} m is outside {}..{} m",
                    CELL_M_RANGE.0, CELL_M_RANGE.1
                ),
            ));
        }
        let zone = UtmZone::of(bounds.center()).map_err(|e| bad("bounds", e.to_string()))?;
        for c in bounds.corners() {
            let z = UtmZone::of(c).map_err(|e| bad("bounds", e.to_string()))?;
            if z.number != zone.number || (z.letter < 'N') != (zone.letter < 'N') {
                return Err(bad(
                    "bounds",
                    format!(
                        "corner {},{} is in UTM zone {}{}, the centre in {}{}: a map must lie in one zone",
                        c.lat, c.lon, z.number, z.letter, zone.number, zone.letter
                    ),
                ));
            }
        }
        let (origin, w, h) = grid_extent(zone, &bounds, cell_m).map_err(|m| bad("bounds", m))?;
        if w * h > MAX_CELLS as f64 {
            return Err(bad(
                "cell_m",
                format!("{w}×{h} cells is more than the {MAX_CELLS} allowed: use larger cells"),
            ));
        }
        for (i, z) in zones.iter().enumerate() {
            check_zone(z, i).map_err(|(f, m)| bad(&f, m))?;
        }
        let mut map = Map {
            name: name.to_string(),
            version: 1,
            zone,
            bounds,
            origin,
            cell_m,
            grid: Grid::new(w as u32, h as u32),
            zones,
        };
        map.rasterize_zones().map_err(|(f, m)| bad(&f, m))?;
        Ok(map)
    }

    /// Re-derives the grid from the zones (all cells free, then each zone
    /// blocks its cells). Hand-edited cells are lost.
    pub fn rasterize_zones(&mut self) -> Result<(), (String, String)> {
        let mut grid = Grid::new(self.grid.width(), self.grid.height());
        let (zone, origin, cell_m) = (self.zone, self.origin, self.cell_m);
        let to_cells = |p: LatLon| -> Result<P, String> {
            let u: Point = zone.to_point(p).map_err(|e| e.to_string())?;
            Ok(((u.x - origin.x) / cell_m, (u.y - origin.y) / cell_m))
        };
        for (i, z) in self.zones.iter().enumerate() {
            let n = rasterize_zone(&mut grid, z, cell_m, to_cells)
                .map_err(|m| (format!("zones[{i}]"), m))?;
            tracing::debug!(target: "planner", zone = %z.name, kind = z.kind(), cells = n, "rasterised zone");
        }
        self.grid = grid;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A zone in plain cell coordinates (identity conversion, 1 m cells).
    fn raster(zone: &Zone, w: u32, h: u32) -> Grid {
        let mut g = Grid::new(w, h);
        rasterize_zone(&mut g, zone, 1.0, |p| Ok((p.lon, p.lat))).expect("raster");
        g
    }

    fn ll(x: f64, y: f64) -> LatLon {
        LatLon::new(y, x)
    }

    fn blocked(g: &Grid) -> Vec<(u32, u32)> {
        let mut v = Vec::new();
        for y in 0..g.height() {
            for x in 0..g.width() {
                if g.is_blocked(Cell::new(x, y)) {
                    v.push((x, y));
                }
            }
        }
        v
    }

    #[test]
    fn circle_blocks_cells_its_grown_disc_touches() {
        let z = Zone {
            name: "c".into(),
            margin_m: 0.0,
            shape: ZoneShape::Circle {
                center: ll(5.5, 5.5),
                radius_m: 0.5,
            },
        };
        // The disc touches the centre cell's edges at exactly 0.5: the four
        // neighbours count (contact counts), diagonals (0.707) do not.
        assert_eq!(
            blocked(&raster(&z, 11, 11)),
            vec![(5, 4), (4, 5), (5, 5), (6, 5), (5, 6)]
        );
        let z = Zone { margin_m: 0.3, ..z };
        assert_eq!(raster(&z, 11, 11).blocked_count(), 9);
    }

    #[test]
    fn line_width_and_margin_grow_the_band() {
        let z = Zone {
            name: "l".into(),
            margin_m: 0.0,
            shape: ZoneShape::Line {
                points: vec![ll(1.5, 5.5), ll(8.5, 5.5)],
                width_m: 0.2,
            },
        };
        let g = raster(&z, 10, 11);
        assert_eq!(g.blocked_count(), 8); // cells 1..=8 of row 5
        let z = Zone { margin_m: 1.0, ..z }; // reach 1.1 > 1: rows 4..=6, columns 0..=9
        let g = raster(&z, 10, 11);
        assert!(
            g.is_blocked(Cell::new(0, 5))
                && g.is_blocked(Cell::new(5, 4))
                && g.is_blocked(Cell::new(5, 6))
        );
        assert!(!g.is_blocked(Cell::new(5, 3)) && !g.is_blocked(Cell::new(5, 7)));
    }

    #[test]
    fn polygon_interior_edges_and_margin() {
        let square = vec![ll(2.0, 2.0), ll(8.0, 2.0), ll(8.0, 8.0), ll(2.0, 8.0)];
        let z = Zone {
            name: "p".into(),
            margin_m: 0.0,
            shape: ZoneShape::Polygon {
                rings: vec![square],
            },
        };
        let g = raster(&z, 10, 10);
        // Boundary x = 2 touches column 1 too (contact counts): columns 1..=8.
        assert!(g.is_blocked(Cell::new(1, 5)) && g.is_blocked(Cell::new(8, 5)));
        assert!(!g.is_blocked(Cell::new(0, 5)) && !g.is_blocked(Cell::new(9, 5)));
        assert!(g.is_blocked(Cell::new(4, 4)));
        assert_eq!(g.blocked_count(), 64);
        let z2 = Zone { margin_m: 1.5, ..z };
        let g2 = raster(&z2, 10, 10);
        assert!(g2.is_blocked(Cell::new(0, 5)));
        // Deterministic.
        assert_eq!(raster(&z2, 10, 10), g2);
    }

    #[test]
    fn hole_interior_stays_free() {
        let outer = vec![ll(0.0, 0.0), ll(10.0, 0.0), ll(10.0, 10.0), ll(0.0, 10.0)];
        let hole = vec![ll(2.5, 2.5), ll(7.5, 2.5), ll(7.5, 7.5), ll(2.5, 7.5)];
        let z = Zone {
            name: "ring".into(),
            margin_m: 0.0,
            shape: ZoneShape::Polygon {
                rings: vec![outer, hole],
            },
        };
        let g = raster(&z, 10, 10);
        for c in [(3, 3), (5, 5), (6, 6)] {
            assert!(!g.is_blocked(Cell::new(c.0, c.1)), "{c:?}");
        }
        assert!(g.is_blocked(Cell::new(2, 5)) && g.is_blocked(Cell::new(0, 0)));
    }

    #[test]
    fn build_refuses_two_utm_zones_and_bad_sizes() {
        let b = Bounds {
            south: 39.7,
            west: -120.1,
            north: 39.8,
            east: -119.9,
        };
        let e = Map::build("x", vec![], b, 70.0).expect_err("two zones");
        assert_eq!(e.field(), Some("bounds"));
        let b = Bounds {
            south: 39.7,
            west: -119.95,
            north: 39.8,
            east: -119.9,
        };
        assert_eq!(
            Map::build("x", vec![], b, 0.9).expect_err("cell").field(),
            Some("cell_m")
        );
        assert_eq!(
            Map::build("x", vec![], b, 1.0)
                .expect_err("too big")
                .field(),
            Some("cell_m")
        );
        let m = Map::build("x", vec![], b, 70.0).expect("ok");
        assert_eq!(
            m.zone,
            UtmZone {
                number: 11,
                letter: 'S'
            }
        );
        assert_eq!(m.grid.blocked_count(), 0);
        assert_eq!(Map::from_json(&m.to_json(), "mem").expect("valid"), m);
    }
}
