//! Planning on a [`Map`] in UTM metres — what `aStarSearchMap` hands to
//! `waypoint_attract`: the smoothed waypoints from the rover's position to
//! the goal around every no-go cell.
//!
//! A start or goal inside a blocked cell (GPS noise, a CanSat that landed in
//! a no-go zone) is moved to the nearest free cell and reported, so the
//! caller can log it; a point off the map, no path, or a spent budget is an
//! error, and the controller then falls back to steering straight at the
//! goal (thesis 3.2.3).

use super::astar::{PlanError, SearchWorkspace};
use super::grid::Cell;
use super::map_file::Map;
use super::smooth::{cell_center, for_each_touched_cell, shortcut, CellPoint};
use crate::geo::Point;

/// A planned route.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    /// Smoothed waypoints, excluding the start, ending exactly at `to` (or at
    /// the centre of the free cell the goal was moved to).
    pub waypoints: Vec<Point>,
    /// Length of the polyline `from`, waypoints… (metres).
    pub cost_m: f64,
    /// The unsmoothed A* cost × cell size (metres).
    pub grid_cost_m: f64,
    /// Set when the start was in a blocked cell: the free cell planned from.
    pub start_moved: Option<Cell>,
    /// Set when the goal was in a blocked cell: the free cell planned to.
    pub goal_moved: Option<Cell>,
    /// Work units the search spent (what the budget counts).
    pub expanded: usize,
}

/// Why no route was produced.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RouteError {
    #[error("start ({:.1}, {:.1}) is outside the map", .0.x, .0.y)]
    StartOffMap(Point),
    #[error("goal ({:.1}, {:.1}) is outside the map", .0.x, .0.y)]
    GoalOffMap(Point),
    #[error("the map has no free cell")]
    NoFreeCell,
    #[error("no path from start to goal ({expanded} cells searched)")]
    NoPath { expanded: usize },
    #[error("planning budget exhausted after {expanded} cells")]
    BudgetExhausted { expanded: usize },
}

/// How far smoothed legs keep from blocked cells, metres. A rover follows
/// its route with a few metres of GPS error and cuts corners when it passes
/// a waypoint; a shortcut that grazes a no-go cell would take it in. Capped
/// at 0.45 of a cell, so the A* legs between cell centres always qualify.
pub const DEFAULT_CLEARANCE_M: f64 = 20.0;

/// Plans with a fresh search workspace and the default clearance. See [`plan_with`].
pub fn plan(map: &Map, from: Point, to: Point, budget_nodes: usize) -> Result<Route, RouteError> {
    plan_with(
        &mut SearchWorkspace::new(),
        map,
        from,
        to,
        budget_nodes,
        DEFAULT_CLEARANCE_M,
    )
}

/// Plans from `from` to `to` (UTM metres, the map's zone) with the jump-point
/// search ([`SearchWorkspace::search`]), spending at most `budget_nodes` of
/// its work units (expanded jump points plus 64-cell words scanned, see
/// `jps.rs`; `Route::expanded` reports them), reusing `ws` between calls. Smoothing takes a
/// shortcut only when a corridor `clearance_m` either side of it touches no
/// blocked cell.
pub fn plan_with(
    ws: &mut SearchWorkspace,
    map: &Map,
    from: Point,
    to: Point,
    budget_nodes: usize,
    clearance_m: f64,
) -> Result<Route, RouteError> {
    let grid = &map.grid;
    let start = map.cell_of(from).ok_or(RouteError::StartOffMap(from))?;
    let goal = map.cell_of(to).ok_or(RouteError::GoalOffMap(to))?;
    let moved = |c: Cell, what: &str| -> Result<Option<Cell>, RouteError> {
        if !grid.is_blocked(c) {
            return Ok(None);
        }
        let free = grid.nearest_free(c).ok_or(RouteError::NoFreeCell)?;
        tracing::info!(target: "planner", "{what} cell ({}, {}) is blocked: planning from/to nearest free cell ({}, {})", c.x, c.y, free.x, free.y);
        Ok(Some(free))
    };
    let start_moved = moved(start, "start")?;
    let goal_moved = moved(goal, "goal")?;
    let s = start_moved.unwrap_or(start);
    let t = goal_moved.unwrap_or(goal);
    let path = ws.search(grid, s, t, budget_nodes).map_err(|e| match e {
        PlanError::BudgetExhausted { expanded } => RouteError::BudgetExhausted { expanded },
        PlanError::NoPath { expanded } => RouteError::NoPath { expanded },
        // Start/goal were checked and moved above; anything else is "no path".
        _ => RouteError::NoPath { expanded: 0 },
    })?;

    // The polyline to smooth: the true start, the A* cell centres, the true
    // goal when it is in a free cell. Every consecutive leg of it is clear
    // (A* moves are, and the end legs stay inside free end cells), except the
    // leg out of a blocked start, which no smoothing can make clear.
    let mut pts: Vec<CellPoint> = Vec::with_capacity(path.cells.len() + 2);
    let from_c = map.to_cell_coords(from);
    pts.push(from_c);
    pts.extend(path.cells.iter().map(|&c| cell_center(c)));
    if goal_moved.is_none() {
        pts.push(map.to_cell_coords(to));
    }
    let free = |x: i64, y: i64| !(grid.in_bounds_i(x, y) && grid.is_blocked_i(x, y));
    let offset = (clearance_m.max(0.0) / map.cell_m).min(0.45);
    // The corridor is checked as its centre line and its two edges: lines
    // less than a cell apart, so no blocked cell fits between them.
    let clear = |a: CellPoint, b: CellPoint| {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = dx.hypot(dy);
        if !for_each_touched_cell(a, b, free) {
            return false;
        }
        if offset == 0.0 || len == 0.0 {
            return true;
        }
        let (nx, ny) = (-dy / len * offset, dx / len * offset);
        [1.0, -1.0].iter().all(|s| {
            for_each_touched_cell(
                (a.0 + s * nx, a.1 + s * ny),
                (b.0 + s * nx, b.1 + s * ny),
                free,
            )
        })
    };
    let smooth = shortcut(&pts, clear);
    let mut waypoints: Vec<Point> = smooth[1..]
        .iter()
        .map(|&c| map.from_cell_coords(c))
        .collect();
    // Exact endpoint, not a round trip through cell coordinates.
    if goal_moved.is_none() {
        if let Some(last) = waypoints.last_mut() {
            *last = to;
        }
    }
    let mut cost_m = 0.0;
    let mut prev = from;
    for &w in &waypoints {
        cost_m += prev.distance(w);
        prev = w;
    }
    tracing::debug!(target: "planner", waypoints = waypoints.len(), cost_m, grid_cost_m = path.cost * map.cell_m, expanded = path.expanded, "planned route");
    Ok(Route {
        waypoints,
        cost_m,
        grid_cost_m: path.cost * map.cell_m,
        start_moved,
        goal_moved,
        expanded: path.expanded,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::LatLon;
    use crate::planner::map_file::{Bounds, Zone, ZoneShape};

    fn map_with_wall() -> Map {
        let bounds = Bounds {
            south: 39.78,
            west: -119.99,
            north: 39.81,
            east: -119.95,
        };
        let mut m = Map::build("t", vec![], bounds, 50.0).expect("map");
        // A wall across the middle column, with a gap near the top.
        let x = m.grid.width() / 2;
        for y in 0..m.grid.height() - 3 {
            m.grid.set_blocked(Cell::new(x, y), true);
        }
        m
    }

    #[test]
    fn route_goes_round_the_wall_and_never_crosses_it() {
        let m = map_with_wall();
        let from = m.from_cell_coords((3.3, 2.7));
        let to = m.from_cell_coords((f64::from(m.grid.width()) - 3.2, 2.2));
        let r = plan(&m, from, to, 1_000_000).expect("route");
        assert_eq!(*r.waypoints.last().expect("some"), to);
        assert!(
            r.waypoints.len() >= 2 && r.waypoints.len() <= 4,
            "{:?}",
            r.waypoints
        );
        let mut prev = from;
        for &w in &r.waypoints {
            assert!(!m.segment_crosses_blocked(prev, w), "{prev:?} -> {w:?}");
            prev = w;
        }
        assert!(r.cost_m <= r.grid_cost_m + 2.0 * m.cell_m);
        assert!(r.cost_m > from.distance(to));
        assert_eq!((r.start_moved, r.goal_moved), (None, None));
    }

    #[test]
    fn blocked_ends_are_moved_and_reported() {
        let m = map_with_wall();
        let x = m.grid.width() / 2;
        let inside = m.cell_center(Cell::new(x, 5));
        let to = m.cell_center(Cell::new(1, 1));
        let r = plan(&m, inside, to, 1_000_000).expect("route");
        assert_eq!(r.start_moved, Some(Cell::new(x - 1, 5)));
        let r = plan(&m, to, inside, 1_000_000).expect("route");
        assert_eq!(r.goal_moved, Some(Cell::new(x - 1, 5)));
        assert_eq!(
            *r.waypoints.last().expect("some"),
            m.cell_center(Cell::new(x - 1, 5))
        );
    }

    #[test]
    fn errors_off_map_no_path_and_budget() {
        let mut m = map_with_wall();
        let a = m.cell_center(Cell::new(1, 1));
        let b = m.cell_center(Cell::new(m.grid.width() - 2, 1));
        let off = Point::new(m.origin.x - 10.0, m.origin.y);
        assert_eq!(plan(&m, off, b, 1000), Err(RouteError::StartOffMap(off)));
        assert_eq!(plan(&m, a, off, 1000), Err(RouteError::GoalOffMap(off)));
        // The budget is in the search's work units; it stops within one
        // line scan of spending them.
        let r = plan(&m, a, b, 10);
        assert!(
            matches!(r, Err(RouteError::BudgetExhausted { expanded }) if (10..20).contains(&expanded)),
            "{r:?}"
        );
        let x = m.grid.width() / 2;
        for y in 0..m.grid.height() {
            m.grid.set_blocked(Cell::new(x, y), true);
        }
        assert!(matches!(
            plan(&m, a, b, 1_000_000),
            Err(RouteError::NoPath { .. })
        ));
    }

    #[test]
    fn same_cell_is_one_straight_leg() {
        let bounds = Bounds {
            south: 39.78,
            west: -119.99,
            north: 39.81,
            east: -119.95,
        };
        let zones = vec![Zone {
            name: "tower".into(),
            margin_m: 0.0,
            shape: ZoneShape::Circle {
                center: LatLon::new(39.80, -119.96),
                radius_m: 30.0,
            },
        }];
        let m = Map::build("t", zones, bounds, 100.0).expect("map");
        let a = m.from_cell_coords((2.2, 2.2));
        let b = m.from_cell_coords((2.8, 2.6));
        let r = plan(&m, a, b, 10).expect("route");
        assert_eq!(r.waypoints, vec![b]);
        assert!((r.cost_m - a.distance(b)).abs() < 1e-9);
    }

    #[test]
    fn white_lake_map_is_valid_reproducible_and_routes_round_the_line() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../maps/white_lake.json");
        let m = Map::load(path).expect("white_lake.json");
        // Re-rasterising its zones gives the stored bits.
        let rebuilt = Map::build(&m.name, m.zones.clone(), m.bounds, m.cell_m).expect("build");
        assert_eq!(rebuilt.grid, m.grid);
        assert_eq!(rebuilt.origin, m.origin);
        let start = m.to_point(LatLon::new(39.7905, -119.9730)).expect("start");
        let landing = m
            .to_point(LatLon::new(39.7975, -119.9660))
            .expect("landing");
        assert!(
            m.segment_crosses_blocked(start, landing),
            "the line must bisect the direct path"
        );
        for (a, b) in [(start, landing), (landing, start)] {
            let r = plan(&m, a, b, 100_000).expect("route");
            assert_eq!(*r.waypoints.last().expect("some"), b);
            let mut prev = a;
            for &w in &r.waypoints {
                assert!(!m.segment_crosses_blocked(prev, w));
                prev = w;
            }
            assert!(r.waypoints.len() >= 2);
        }
    }
}
