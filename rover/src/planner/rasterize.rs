//! Zones -> blocked cells, and building a [`Map`] from zones and bounds.
//!
//! The rule is conservative: a cell is blocked when any part of the zone,
//! grown by its margin, touches the cell's square (boundary contact counts).
//! Lines are grown by half their width plus the margin, circles by the
//! margin. The geometry is done in the map's UTM frame (in cell units), so a
//! 15 m margin is 15 m on the ground. The result depends only on the inputs:
//! the same zones always give the same bits.

use super::grid::{Cell, Grid};
use super::limits::{check_zone_limits, MAX_RASTER_WORK};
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

/// Even-odd point-in-polygon over all rings (holes subtract); the oracle
/// [`mark_interior`] must agree with.
#[cfg(test)]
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

/// The candidate cells of one zone: the zone's bounding box grown by its
/// reach, clamped to the grid. Cells outside it are never blocked.
#[derive(Debug, Clone, Copy)]
struct Window {
    cx0: u32,
    cx1: u32,
    cy0: u32,
    cy1: u32,
}

impl Window {
    fn width(&self) -> usize {
        (self.cx1 - self.cx0) as usize
    }
    fn len(&self) -> usize {
        self.width() * (self.cy1 - self.cy0) as usize
    }
    fn index(&self, cx: u32, cy: u32) -> usize {
        (cy - self.cy0) as usize * self.width() + (cx - self.cx0) as usize
    }
    /// Cells `floor(lo)..=floor(hi)` of an axis, clamped to `a..b`.
    fn span(lo: f64, hi: f64, a: u32, b: u32) -> std::ops::Range<u32> {
        if !(lo.is_finite() && hi.is_finite()) || b <= a {
            return a..a;
        }
        let lo = lo.floor().clamp(f64::from(a), f64::from(b)) as u32;
        let hi = (hi.floor() + 1.0).clamp(f64::from(a), f64::from(b)) as u32;
        lo..hi.max(lo)
    }
}

/// Marks (in `hit`) every window cell within `limit` of segment `a`–`b`.
/// Row by row, only the cells near the part of the segment that can reach
/// that row are tested, so the cost grows with the segment's length and
/// reach, not with the window. The exact test is the same as
/// [`dist_segment_square`] everywhere: the pruning only skips cells that
/// are provably farther than `limit`.
fn mark_segment(win: &Window, hit: &mut [bool], a: P, b: P, limit: f64) {
    // One extra cell of slack on every side absorbs rounding in the bounds.
    let rows = Window::span(
        a.1.min(b.1) - limit - 1.0,
        a.1.max(b.1) + limit + 1.0,
        win.cy0,
        win.cy1,
    );
    let d = sub(b, a);
    for cy in rows {
        let y = f64::from(cy);
        // The part of the segment with y in [cy - limit, cy + 1 + limit]
        // (plus slack): any point of the segment within `limit` of this
        // row's cells lies on it.
        let (ylo, yhi) = (y - limit - 1.0, y + 2.0 + limit);
        let (t0, t1) = if d.1 == 0.0 {
            if a.1 < ylo || a.1 > yhi {
                continue;
            }
            (0.0, 1.0)
        } else {
            let (ta, tb) = ((ylo - a.1) / d.1, (yhi - a.1) / d.1);
            (ta.min(tb).max(0.0), ta.max(tb).min(1.0))
        };
        if t0 > t1 {
            continue;
        }
        let (xa, xb) = (a.0 + t0 * d.0, a.0 + t1 * d.0);
        let cols = Window::span(
            xa.min(xb) - limit - 2.0,
            xa.max(xb) + limit + 1.0,
            win.cx0,
            win.cx1,
        );
        for cx in cols {
            let i = win.index(cx, cy);
            if !hit[i] && dist_segment_square(a, b, f64::from(cx), y) <= limit {
                hit[i] = true;
            }
        }
    }
}

/// Marks every window cell whose centre is inside the rings (even-odd, the
/// same crossing rule as [`inside_rings`]): each edge adds its crossing to
/// the rows whose centre line it crosses, then each row is swept once.
fn mark_interior(win: &Window, hit: &mut [bool], rings: &[Vec<P>]) {
    let rows = (win.cy1 - win.cy0) as usize;
    let mut crossings: Vec<Vec<f64>> = vec![Vec::new(); rows];
    for ring in rings {
        let n = ring.len();
        for i in 0..n {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            let span = Window::span(a.1.min(b.1) - 1.5, a.1.max(b.1) + 0.5, win.cy0, win.cy1);
            for cy in span {
                let py = f64::from(cy) + 0.5;
                if (a.1 > py) != (b.1 > py) {
                    let x = a.0 + (py - a.1) / (b.1 - a.1) * (b.0 - a.0);
                    crossings[(cy - win.cy0) as usize].push(x);
                }
            }
        }
    }
    for (r, xs) in crossings.iter_mut().enumerate() {
        if xs.is_empty() {
            continue;
        }
        xs.sort_by(f64::total_cmp);
        let cy = win.cy0 + r as u32;
        // `passed` counts crossings at or left of the centre; the centre is
        // inside when an odd number lie strictly right of it.
        let mut passed = 0;
        for cx in win.cx0..win.cx1 {
            let px = f64::from(cx) + 0.5;
            while passed < xs.len() && xs[passed] <= px {
                passed += 1;
            }
            if (xs.len() - passed) % 2 == 1 {
                hit[win.index(cx, cy)] = true;
            }
        }
    }
}

/// A zone's geometry in cell units, how far it reaches past it, and the
/// window of cells it can touch (`None`: nothing to draw).
type Prepared = (Vec<Vec<P>>, f64, Option<Window>);

fn prepare(
    grid: &Grid,
    zone: &Zone,
    cell_m: f64,
    to_cells: impl Fn(LatLon) -> Result<P, String>,
) -> Result<Prepared, String> {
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
        return Ok((pts, grow, None));
    }
    // Candidate cells: the bounding box grown by the reach, clamped to the grid.
    let clamp_x = |v: f64| v.clamp(0.0, f64::from(grid.width())) as u32;
    let clamp_y = |v: f64| v.clamp(0.0, f64::from(grid.height())) as u32;
    let win = Window {
        cx0: clamp_x((x0 - grow).floor() - 1.0),
        cx1: clamp_x((x1 + grow).floor() + 1.0).min(grid.width()),
        cy0: clamp_y((y0 - grow).floor() - 1.0),
        cy1: clamp_y((y1 + grow).floor() + 1.0).min(grid.height()),
    };
    if win.cx1 <= win.cx0 || win.cy1 <= win.cy0 {
        return Ok((pts, grow, None));
    }
    Ok((pts, grow, Some(win)))
}

/// Marks the cells a zone blocks. `to_cells` converts lat/lon into the
/// map's continuous cell coordinates; `cell_m` converts metres to cells.
/// Returns how many cells the zone touched (blocked or already blocked).
///
/// The cost grows with the zone's window plus its edges' length and reach
/// (a row sweep for polygon interiors, a per-row band around each edge),
/// not with cells × edges; the cells are exactly those of testing every
/// window cell against every edge.
pub fn rasterize_zone(
    grid: &mut Grid,
    zone: &Zone,
    cell_m: f64,
    to_cells: impl Fn(LatLon) -> Result<P, String>,
) -> Result<usize, String> {
    let (pts, grow, win) = prepare(grid, zone, cell_m, to_cells)?;
    let Some(win) = win else {
        return Ok(0);
    };
    let limit = grow + EPS;
    let mut hit = vec![false; win.len()];
    let near_point = |p: P, hit: &mut [bool]| {
        let rows = Window::span(p.1 - limit - 1.0, p.1 + limit, win.cy0, win.cy1);
        for cy in rows {
            let cols = Window::span(p.0 - limit - 1.0, p.0 + limit, win.cx0, win.cx1);
            for cx in cols {
                if dist_point_square(p, f64::from(cx), f64::from(cy)) <= limit {
                    hit[win.index(cx, cy)] = true;
                }
            }
        }
    };
    match &zone.shape {
        ZoneShape::Circle { .. } => near_point(pts[0][0], &mut hit),
        ZoneShape::Line { .. } => {
            let line = &pts[0];
            if line.len() == 1 {
                near_point(line[0], &mut hit);
            } else {
                for s in line.windows(2) {
                    mark_segment(&win, &mut hit, s[0], s[1], limit);
                }
            }
        }
        ZoneShape::Polygon { .. } => {
            mark_interior(&win, &mut hit, &pts);
            for ring in &pts {
                let n = ring.len();
                for i in 0..n {
                    mark_segment(&win, &mut hit, ring[i], ring[(i + 1) % n], limit);
                }
            }
        }
    }
    let mut touched = 0;
    for cy in win.cy0..win.cy1 {
        for cx in win.cx0..win.cx1 {
            if hit[win.index(cx, cy)] {
                grid.set_blocked(Cell::new(cx, cy), true);
                touched += 1;
            }
        }
    }
    Ok(touched)
}

/// About how many cell tests [`rasterize_zone`] does for `zone`: the
/// window swept for a polygon's interior, plus each edge's band of rows
/// (its length and reach, times the band's width).
fn raster_work(
    grid: &Grid,
    zone: &Zone,
    cell_m: f64,
    to_cells: impl Fn(LatLon) -> Result<P, String>,
) -> Result<u64, String> {
    let (pts, grow, win) = prepare(grid, zone, cell_m, to_cells)?;
    let Some(win) = win else {
        return Ok(0);
    };
    let window = win.len() as f64;
    let band = 2.0 * grow + 4.0;
    let edge = |a: P, b: P| ((a.0 - b.0).abs() + (a.1 - b.1).abs() + band) * band;
    let work = match &zone.shape {
        ZoneShape::Circle { .. } => band * band,
        ZoneShape::Line { .. } => {
            let line = &pts[0];
            band * band + line.windows(2).map(|s| edge(s[0], s[1])).sum::<f64>()
        }
        ZoneShape::Polygon { .. } => {
            window
                + pts
                    .iter()
                    .map(|r| {
                        (0..r.len())
                            .map(|i| edge(r[i], r[(i + 1) % r.len()]))
                            .sum::<f64>()
                    })
                    .sum::<f64>()
        }
    };
    // No zone costs more than testing its whole window against each edge.
    Ok(work.min(window * (super::limits::vertices(zone) as f64 + 1.0)) as u64)
}

/// The rasteriser this module had before the row sweep: every window cell
/// against every edge. Kept as the oracle the fast one must equal.
#[cfg(test)]
fn rasterize_zone_oracle(
    grid: &mut Grid,
    zone: &Zone,
    cell_m: f64,
    to_cells: impl Fn(LatLon) -> Result<P, String>,
) -> Result<usize, String> {
    let (pts, grow, win) = prepare(grid, zone, cell_m, to_cells)?;
    let Some(win) = win else {
        return Ok(0);
    };
    let limit = grow + EPS;
    let mut touched = 0;
    for cy in win.cy0..win.cy1 {
        for cx in win.cx0..win.cx1 {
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
        check_zone_limits(&zones).map_err(|e| bad(&e.field, e.message))?;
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
        let mut work = 0u64;
        for (i, z) in self.zones.iter().enumerate() {
            work +=
                raster_work(&grid, z, cell_m, to_cells).map_err(|m| (format!("zones[{i}]"), m))?;
        }
        if work > MAX_RASTER_WORK {
            return Err((
                "zones".into(),
                format!(
                    "rasterising these zones takes about {work} cell tests, more than the \
                     {MAX_RASTER_WORK} allowed: use fewer or smaller zones, or larger cells"
                ),
            ));
        }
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

    /// The row-sweep rasteriser blocks exactly the cells of the old
    /// every-cell-against-every-edge one, on random polygons (holes and
    /// self-crossings included), lines and circles, partly off the grid.
    #[test]
    fn fast_rasteriser_equals_the_oracle_on_random_zones() {
        use rand::{Rng, SeedableRng};
        let seed = 0x5eed_2026_u64;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        for case in 0..400 {
            let (w, h) = (rng.random_range(1..40u32), rng.random_range(1..40u32));
            let pt = |rng: &mut rand_chacha::ChaCha8Rng| {
                // Sometimes on exact cell corners and edges (contact cases).
                if rng.random_bool(0.3) {
                    ll(
                        f64::from(rng.random_range(-3..45i32)) / 2.0,
                        f64::from(rng.random_range(-3..45i32)) / 2.0,
                    )
                } else {
                    ll(rng.random_range(-5.0..45.0), rng.random_range(-5.0..45.0))
                }
            };
            let margin_m = if rng.random_bool(0.3) {
                0.0
            } else {
                rng.random_range(0.0..4.0)
            };
            let shape = match rng.random_range(0..3) {
                0 => ZoneShape::Polygon {
                    rings: (0..rng.random_range(1..3))
                        .map(|_| (0..rng.random_range(3..12)).map(|_| pt(&mut rng)).collect())
                        .collect(),
                },
                1 => ZoneShape::Line {
                    points: (0..rng.random_range(1..8)).map(|_| pt(&mut rng)).collect(),
                    width_m: rng.random_range(0.01..3.0),
                },
                _ => ZoneShape::Circle {
                    center: pt(&mut rng),
                    radius_m: rng.random_range(0.01..6.0),
                },
            };
            let zone = Zone {
                name: "random".into(),
                margin_m,
                shape,
            };
            let cell_m = [1.0, 0.5, 1.7][case % 3];
            let to_cells = |p: LatLon| Ok((p.lon / cell_m, p.lat / cell_m));
            let (mut fast, mut slow) = (Grid::new(w, h), Grid::new(w, h));
            let n_fast = rasterize_zone(&mut fast, &zone, cell_m, to_cells).expect("fast");
            let n_slow = rasterize_zone_oracle(&mut slow, &zone, cell_m, to_cells).expect("slow");
            assert_eq!(
                (blocked(&fast), n_fast),
                (blocked(&slow), n_slow),
                "seed {seed:#x}, case {case}: {zone:?} on {w}x{h}, cell_m {cell_m}"
            );
        }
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
