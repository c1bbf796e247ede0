//! Line-of-sight smoothing: turns an A* cell path (a staircase of cell
//! centres) into the few straight legs a rover actually drives, and the exact
//! segment-versus-blocked-cell test that decides whether a leg is safe.
//!
//! Coordinates here are continuous cell units: cell `(x, y)` is the closed
//! square `[x, x+1] × [y, y+1]`, its centre `(x + 0.5, y + 0.5)`. A segment
//! "touches" a cell when the closed segment and the closed square share a
//! point — so a leg through the exact corner of a blocked cell, or along its
//! edge, counts as touching it (conservative, and consistent with A*'s
//! no-corner-cutting rule: every single A* move is itself clear).

use super::grid::{Cell, Grid};

/// A point in continuous cell coordinates.
pub type CellPoint = (f64, f64);

/// Slack (in cells) added around a segment before deciding which cells it
/// touches, so rounding never lets a leg graze a corner unnoticed.
const EPS: f64 = 1e-9;

/// The centre of a cell in continuous cell coordinates.
pub fn cell_center(c: Cell) -> CellPoint {
    (f64::from(c.x) + 0.5, f64::from(c.y) + 0.5)
}

/// Calls `visit(x, y)` for every cell (possibly off the grid) whose closed
/// square touches the closed segment `a`–`b`, column by column; stops early
/// and returns `false` as soon as `visit` returns `false`.
pub fn for_each_touched_cell(
    a: CellPoint,
    b: CellPoint,
    mut visit: impl FnMut(i64, i64) -> bool,
) -> bool {
    if !(a.0.is_finite() && a.1.is_finite() && b.0.is_finite() && b.1.is_finite()) {
        return false;
    }
    let (xmin, xmax) = (a.0.min(b.0), a.0.max(b.0));
    // Column X's square spans [X, X+1]; it touches x ∈ [xmin, xmax] when
    // X ≤ xmax and X + 1 ≥ xmin.
    let x_first = (xmin - EPS).ceil() as i64 - 1;
    let x_last = (xmax + EPS).floor() as i64;
    let dx = b.0 - a.0;
    for col in x_first..=x_last {
        // The part of the segment whose x lies in this column.
        let (ylo, yhi) = if dx.abs() < EPS {
            (a.1.min(b.1), a.1.max(b.1))
        } else {
            let x0 = (col as f64).max(xmin);
            let x1 = (col as f64 + 1.0).min(xmax);
            let y_at = |x: f64| a.1 + (x - a.0) * (b.1 - a.1) / dx;
            let (y0, y1) = (y_at(x0), y_at(x1));
            (y0.min(y1), y0.max(y1))
        };
        let y_first = (ylo - EPS).ceil() as i64 - 1;
        let y_last = (yhi + EPS).floor() as i64;
        for row in y_first..=y_last {
            if !visit(col, row) {
                return false;
            }
        }
    }
    true
}

/// True when the straight segment `a`–`b` (continuous cell coordinates)
/// touches no blocked cell. Off-grid cells count as blocked, as everywhere
/// in the planner.
pub fn segment_clear(grid: &Grid, a: CellPoint, b: CellPoint) -> bool {
    for_each_touched_cell(a, b, |x, y| !grid.is_blocked_i(x, y))
}

/// Greedy line-of-sight shortcutting of a polyline: from each kept point,
/// skip ahead to the farthest following point still reachable by a clear
/// straight leg (`clear(from, to)`). First and last points are always kept;
/// a leg that was not clear in the input stays as it was.
pub fn shortcut(
    points: &[CellPoint],
    mut clear: impl FnMut(CellPoint, CellPoint) -> bool,
) -> Vec<CellPoint> {
    let Some(&first) = points.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut anchor = first;
    for k in 1..points.len().saturating_sub(1) {
        if !clear(anchor, points[k + 1]) {
            out.push(points[k]);
            anchor = points[k];
        }
    }
    if points.len() > 1 {
        out.push(points[points.len() - 1]);
    }
    out
}

/// Smooths an A* cell path into waypoints at cell centres (first and last
/// cell included), taking a shortcut only when [`segment_clear`] holds.
pub fn smooth_path(grid: &Grid, cells: &[Cell]) -> Vec<CellPoint> {
    let centres: Vec<CellPoint> = cells.iter().map(|&c| cell_center(c)).collect();
    shortcut(&centres, |a, b| segment_clear(grid, a, b))
}

/// Length of a polyline.
pub fn polyline_length(points: &[CellPoint]) -> f64 {
    points
        .windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::astar::astar;

    fn touched(a: CellPoint, b: CellPoint) -> Vec<(i64, i64)> {
        let mut v = Vec::new();
        for_each_touched_cell(a, b, |x, y| {
            v.push((x, y));
            true
        });
        v.sort();
        v
    }

    #[test]
    fn touched_cells_are_the_closed_supercover() {
        // Inside one row: only the cells passed through.
        assert_eq!(
            touched((0.5, 0.5), (2.5, 0.5)),
            vec![(0, 0), (1, 0), (2, 0)]
        );
        // Through exact corners: all four cells round each corner count.
        let d = touched((0.5, 0.5), (1.5, 1.5));
        assert_eq!(d, vec![(0, 0), (0, 1), (1, 0), (1, 1)]);
        // Along a grid line: both sides count.
        assert_eq!(touched((1.0, 0.2), (1.0, 0.8)), vec![(0, 0), (1, 0)]);
        // A shallow slope crosses into the next row only where it should.
        let s = touched((0.5, 0.5), (4.5, 1.5));
        assert!(s.contains(&(2, 0)) && s.contains(&(2, 1)));
        assert!(!s.contains(&(0, 1)) && !s.contains(&(4, 0)));
    }

    #[test]
    fn corner_touch_is_not_clear() {
        let mut g = Grid::new(3, 3);
        g.set_blocked(Cell::new(1, 0), true);
        assert!(!segment_clear(&g, (0.5, 0.5), (1.5, 1.5)));
        assert!(segment_clear(&g, (0.5, 0.5), (0.5, 2.5)));
        // A point exactly on the grid's edge touches the off-map cell.
        assert!(!segment_clear(&g, (0.0, 0.5), (0.5, 0.5)));
    }

    #[test]
    fn smoothing_keeps_only_needed_corners_and_stays_clear() {
        let mut g = Grid::new(12, 12);
        for y in 0..10 {
            g.set_blocked(Cell::new(6, y), true);
        }
        let p = astar(&g, Cell::new(0, 0), Cell::new(11, 0), usize::MAX).expect("path");
        let w = smooth_path(&g, &p.cells);
        assert!(w.len() <= 4, "{w:?}");
        assert_eq!(w[0], (0.5, 0.5));
        assert_eq!(w[w.len() - 1], (11.5, 0.5));
        for leg in w.windows(2) {
            assert!(segment_clear(&g, leg[0], leg[1]), "{leg:?}");
        }
        assert!(polyline_length(&w) <= p.cost + 1e-9);
        assert!(smooth_path(&g, &[]).is_empty());
        assert_eq!(smooth_path(&g, &[Cell::new(0, 0)]), vec![(0.5, 0.5)]);
    }
}
