//! Planner benchmark: our A* against the `pathfinding` crate's A* on the same
//! grids, in the same run, with the same moves (8-connected, no corner
//! cutting) and the same octile heuristic. One JSON object per line on
//! stdout: `grid, case, ours_ms, peer_ms, ratio, same_cost` (plus expansion
//! counts). Times are the best of several repetitions.
//!
//! `cargo run --release -p rover --example bench_planner`

use pathfinding::directed::astar::astar as peer_astar;
use rover::planner::{Cell, Grid, PlanError, SearchWorkspace};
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
}

fn open(n: u32) -> Case {
    Case {
        name: "open",
        grid: Grid::new(n, n),
        start: Cell::new(0, 0),
        goal: Cell::new(n - 1, n - 1),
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

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn main() {
    for n in [100u32, 1000, 4000] {
        let reps = match n {
            100 => 50,
            1000 => 7,
            _ => 2,
        };
        for case in [open(n), wall(n), random20(n)] {
            let mut ws = SearchWorkspace::new();
            let mut ours_ms = f64::INFINITY;
            let mut ours = None;
            for _ in 0..reps {
                let t = Instant::now();
                let r = ws.search(&case.grid, case.start, case.goal, usize::MAX);
                ours_ms = ours_ms.min(ms(t));
                ours = Some(r);
            }
            let mut peer_ms = f64::INFINITY;
            let mut peer = None;
            for _ in 0..reps {
                let t = Instant::now();
                let r = run_peer(&case);
                peer_ms = peer_ms.min(ms(t));
                peer = Some(r);
            }
            let ours_cost = match &ours {
                Some(Ok(p)) => Some(p.cost),
                _ => None,
            };
            let expanded = match &ours {
                Some(Ok(p)) => p.expanded,
                _ => 0,
            };
            let peer_c = peer.flatten().map(|(p, _)| peer_cost(&p));
            let same_cost = match (ours_cost, peer_c) {
                (Some(a), Some(b)) => (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0),
                (None, None) => true,
                _ => false,
            };
            let line = serde_json::json!({
                "grid": format!("{n}x{n}"),
                "case": case.name,
                "ours_ms": (ours_ms * 1000.0).round() / 1000.0,
                "peer_ms": (peer_ms * 1000.0).round() / 1000.0,
                "ratio": ((ours_ms / peer_ms) * 1000.0).round() / 1000.0,
                "same_cost": same_cost,
                "cost": ours_cost,
                "ours_expanded": expanded,
            });
            println!("{line}");
        }
    }
}
