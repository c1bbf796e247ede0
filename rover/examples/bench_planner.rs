//! Planner benchmark: the product's planner — [`SearchWorkspace::search`],
//! jump-point search (`rover/src/planner/jps.rs`), what the route and the
//! controller call — against the `pathfinding` crate's A* on the same grids,
//! in the same run, with the same moves (8-connected, no corner cutting) and
//! the same optimal costs (the peer with the octile heuristic). Both
//! planners are timed under the same two conditions with the same
//! repetitions:
//!
//! - cold: each repetition starts from nothing — ours with a new
//!   [`SearchWorkspace`] (created and dropped inside the timing), the peer as
//!   it always runs (it allocates its open and closed sets per call);
//! - warm: after one untimed warm-up search, repeated searches — ours reusing
//!   its workspace, the peer with its allocator and caches just as warm.
//!
//! One JSON object per line on stdout: `grid, case, planner` (ours: `jps`),
//! `ours_ms, peer_ms, ratio` (warm), `ours_cold_ms, peer_cold_ms,
//! ratio_cold`, `goal` (the ratio both must stay at or under), `meets_goal`,
//! `same_cost`, `cost`, `ours_expanded` (the work units the budget counts:
//! expanded jump points plus 64-cell words scanned). Times are the best of
//! the repetitions. The last case,
//! `map16m`, is a 4 km × 4 km map of 1 m cells (16 million cells) built from
//! no-go zones through the Map Tool's rasteriser ([`Map::build`]) and then
//! planned corner to corner; it adds `build_ms` and `end_to_end_ms` (build +
//! one cold search).
//!
//! `cargo run --release -p rover --example bench_planner`

use pathfinding::directed::astar::astar as peer_astar;
use rover::geo::LatLon;
use rover::planner::{Bounds, Cell, Grid, Map, PlanError, SearchWorkspace, Zone, ZoneShape};
use std::time::Instant;

/// The peer needs `Ord` costs: fixed-point micro-cells.
const PEER_STRAIGHT: u64 = 1_000_000;
const PEER_DIAGONAL: u64 = 1_414_214;

/// Tiny xorshift64 so the random grid needs no extra dependency and is the
/// same on every machine.
struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }
}

struct Case {
    name: &'static str,
    grid: Grid,
    start: Cell,
    goal: Cell,
    /// Time to build the grid, when building it is part of the case.
    build_ms: Option<f64>,
}

fn open(n: u32) -> Case {
    Case {
        name: "open",
        grid: Grid::new(n, n),
        start: Cell::new(0, 0),
        goal: Cell::new(n - 1, n - 1),
        build_ms: None,
    }
}

/// A wall down the middle with a one-cell gap next to the far end: the
/// search has to flood most of the start's side before it finds the gap.
fn wall(n: u32) -> Case {
    let mut grid = Grid::new(n, n);
    let gap = n - 2;
    for y in 0..n {
        if y != gap {
            grid.set_blocked(Cell::new(n / 2, y), true);
        }
    }
    Case {
        name: "wall",
        grid,
        start: Cell::new(0, 0),
        goal: Cell::new(n - 1, 0),
        build_ms: None,
    }
}

/// 20 % random blocked cells, corners forced free. If the corners happen not
/// to be connected, the next seed is tried: the same grid goes to both planners.
fn random20(n: u32) -> Case {
    let (start, goal) = (Cell::new(0, 0), Cell::new(n - 1, n - 1));
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    loop {
        let mut rng = XorShift(seed);
        let mut grid = Grid::new(n, n);
        for y in 0..n {
            for x in 0..n {
                // 20 % of the 2^64 range.
                if rng.next() < u64::MAX / 5 {
                    grid.set_blocked(Cell::new(x, y), true);
                }
            }
        }
        grid.set_blocked(start, false);
        grid.set_blocked(goal, false);
        match SearchWorkspace::new().search(&grid, start, goal, usize::MAX) {
            Err(PlanError::NoPath { .. }) => seed = seed.wrapping_add(1),
            _ => {
                return Case {
                    name: "random20",
                    grid,
                    start,
                    goal,
                    build_ms: None,
                }
            }
        }
    }
}

/// The peer's run: successors without allocation (an array of options), so
/// we measure the search, not `Vec` churn.
fn run_peer(c: &Case) -> Option<(Vec<(u32, u32)>, u64)> {
    let g = &c.grid;
    let (gx, gy) = (i64::from(c.goal.x), i64::from(c.goal.y));
    let free = |x: i64, y: i64| !g.is_blocked_i(x, y);
    peer_astar(
        &(c.start.x, c.start.y),
        |&(x, y)| {
            let (x, y) = (i64::from(x), i64::from(y));
            let mut out = [None; 8];
            let mut k = 0;
            for (dx, dy) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (-1, 1),
                (1, -1),
                (-1, -1),
            ] {
                let (nx, ny) = (x + dx, y + dy);
                if !free(nx, ny) {
                    continue;
                }
                let cost = if dx != 0 && dy != 0 {
                    if !(free(x + dx, y) && free(x, y + dy)) {
                        continue;
                    }
                    PEER_DIAGONAL
                } else {
                    PEER_STRAIGHT
                };
                out[k] = Some(((nx as u32, ny as u32), cost));
                k += 1;
            }
            out.into_iter().flatten()
        },
        |&(x, y)| {
            let dx = (i64::from(x) - gx).unsigned_abs();
            let dy = (i64::from(y) - gy).unsigned_abs();
            let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
            lo * PEER_DIAGONAL + (hi - lo) * PEER_STRAIGHT
        },
        |&(x, y)| x == c.goal.x && y == c.goal.y,
    )
}

/// Real cost of a peer path, from its move counts.
fn peer_cost(path: &[(u32, u32)]) -> f64 {
    path.windows(2)
        .map(|w| {
            if w[0].0 != w[1].0 && w[0].1 != w[1].1 {
                std::f64::consts::SQRT_2
            } else {
                1.0
            }
        })
        .sum()
}

/// Metres east/north of a point, as lat/lon (small-offset approximation; the
/// map only needs the zones somewhere sensible inside its bounds).
fn offset(origin: LatLon, east_m: f64, north_m: f64) -> LatLon {
    const M_PER_DEG: f64 = 111_320.0;
    LatLon::new(
        origin.lat + north_m / M_PER_DEG,
        origin.lon + east_m / (M_PER_DEG * origin.lat.to_radians().cos()),
    )
}

/// The finest map a team would draw: 4 km × 4 km at 1 m cells, on a UTM
/// central meridian, with two long fences that force a zig-zag, a lake
/// polygon and 300 seeded circular no-go zones, rasterised by [`Map::build`].
fn map16m() -> Case {
    const SIDE_M: f64 = 4000.0;
    let sw = LatLon::new(33.0, -105.0);
    let ne = offset(sw, SIDE_M, SIDE_M);
    let bounds = Bounds {
        south: sw.lat,
        west: sw.lon,
        north: ne.lat,
        east: ne.lon,
    };
    let line = |name: &str, pts: &[(f64, f64)]| Zone {
        name: name.to_string(),
        margin_m: 5.0,
        shape: ZoneShape::Line {
            points: pts.iter().map(|&(e, n)| offset(sw, e, n)).collect(),
            width_m: 4.0,
        },
    };
    let mut zones = vec![
        line("south fence", &[(-50.0, 1300.0), (3600.0, 1300.0)]),
        line("north fence", &[(400.0, 2700.0), (4050.0, 2700.0)]),
        Zone {
            name: "lake".to_string(),
            margin_m: 10.0,
            shape: ZoneShape::Polygon {
                rings: vec![[
                    (1500.0, 1500.0),
                    (2300.0, 1450.0),
                    (2600.0, 1900.0),
                    (2400.0, 2400.0),
                    (1800.0, 2500.0),
                    (1400.0, 2100.0),
                ]
                .iter()
                .map(|&(e, n)| offset(sw, e, n))
                .collect()],
            },
        },
    ];
    let mut rng = XorShift(0x2545_F491_4F6C_DD1D);
    let mut unit = || (rng.next() >> 11) as f64 / (1u64 << 53) as f64;
    for k in 0..300 {
        let (e, n) = (100.0 + unit() * 3800.0, 100.0 + unit() * 3800.0);
        zones.push(Zone {
            name: format!("rock {k}"),
            margin_m: 3.0,
            shape: ZoneShape::Circle {
                center: offset(sw, e, n),
                radius_m: 5.0 + unit() * 40.0,
            },
        });
    }
    let t = Instant::now();
    let map = Map::build("bench 4 km at 1 m", zones, bounds, 1.0).expect("map builds");
    let build_ms = ms(t);
    let grid = map.grid;
    let start = grid.nearest_free(Cell::new(0, 0)).expect("a free cell");
    let goal = grid
        .nearest_free(Cell::new(grid.width() - 1, grid.height() - 1))
        .expect("a free cell");
    Case {
        name: "map16m",
        grid,
        start,
        goal,
        build_ms: Some(build_ms),
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Best-of-`reps` time of `f`, after `warmup` untimed calls; returns the
/// last result too.
fn best_of<T>(reps: usize, warmup: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    for _ in 0..warmup {
        std::hint::black_box(f());
    }
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..reps {
        let t = Instant::now();
        let r = f();
        best = best.min(ms(t));
        last = Some(std::hint::black_box(r));
    }
    (best, last.expect("at least one repetition"))
}

fn round3(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

fn main() {
    let run = |grid: String, case: Case| {
        let reps = match case.grid.len() {
            0..=10_000 => 50,
            10_001..=1_000_000 => 7,
            _ => 3,
        };
        let search =
            |ws: &mut SearchWorkspace| ws.search(&case.grid, case.start, case.goal, usize::MAX);
        let (ours_cold, ours) = best_of(reps, 0, || search(&mut SearchWorkspace::new()));
        let (peer_cold, peer) = best_of(reps, 0, || run_peer(&case));
        let mut ws = SearchWorkspace::new();
        let (ours_warm, _) = best_of(reps, 1, || search(&mut ws));
        let (peer_warm, _) = best_of(reps, 1, || run_peer(&case));
        let ours_cost = ours.as_ref().ok().map(|p| p.cost);
        let expanded = ours.as_ref().map_or(0, |p| p.expanded);
        let no_path = matches!(ours, Err(PlanError::NoPath { .. }));
        let peer_c = peer.map(|(p, _)| peer_cost(&p));
        let same_cost = match (ours_cost, peer_c) {
            (Some(a), Some(b)) => (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0),
            (None, None) => no_path,
            _ => false,
        };
        let goal = if case.name == "wall" { 0.2 } else { 0.33 };
        let (ratio_warm, ratio_cold) = (ours_warm / peer_warm, ours_cold / peer_cold);
        let mut line = serde_json::json!({
            "grid": grid,
            "case": case.name,
            "planner": "jps",
            "ours_ms": round3(ours_warm),
            "peer_ms": round3(peer_warm),
            "ratio": round3(ratio_warm),
            "ours_cold_ms": round3(ours_cold),
            "peer_cold_ms": round3(peer_cold),
            "ratio_cold": round3(ratio_cold),
            "goal": goal,
            "meets_goal": ratio_warm <= goal && ratio_cold <= goal,
            "reps": reps,
            "same_cost": same_cost,
            "cost": ours_cost,
            "ours_expanded": expanded,
        });
        if let Some(b) = case.build_ms {
            line["build_ms"] = round3(b).into();
            line["end_to_end_ms"] = round3(b + ours_cold).into();
        }
        println!("{line}");
    };
    for n in [100u32, 1000, 4000] {
        for case in [open(n), wall(n), random20(n)] {
            run(format!("{n}x{n}"), case);
        }
    }
    let case = map16m();
    let grid = format!("{}x{}", case.grid.width(), case.grid.height());
    run(grid, case);
}
