//! Optimal 8-connected A* on a [`Grid`]: straight moves cost 1, diagonal
//! moves sqrt(2), and a diagonal move is allowed only when both orthogonal
//! cells beside it are free (no corner cutting — the Moving AI rule, and what
//! keeps a rover from clipping the corner of a no-go zone).
//!
//! Speed matters because the controller re-plans during a run. The search
//! keeps everything in flat arrays indexed by the grid's padded cell index
//! (the grid's blocked border removes bounds checks), reuses those arrays
//! between searches through a generation stamp instead of clearing them, and
//! never allocates per node. Costs are fixed-point integers (see [`STRAIGHT`]), so
//! priority ties are exact and can be broken towards the larger `g` — which
//! on open ground walks straight down the optimal line instead of flooding
//! the plateau of equal-`f` cells. The reported cost is recomputed in `f64`
//! from the path's move counts. The budget counts expanded nodes, not time,
//! so a plan is reproducible on any machine.

use super::grid::{Cell, Grid};

/// Fixed-point cost of a straight move. 195025/275807 is a continued-fraction
/// convergent of sqrt(2): the best rational approximation of its size, off
/// by 9e-12 relative, so integer-optimal paths are also real-optimal to far
/// better than the 1e-4 the benchmarks publish.
const STRAIGHT: u64 = 195_025;
/// Fixed-point cost of a diagonal move (≈ sqrt(2) × [`STRAIGHT`]).
const DIAGONAL: u64 = 275_807;
/// Low bits of the heap priority that hold the tie-break.
const TIE_BITS: u32 = 20;
const TIE_MAX: u64 = (1 << TIE_BITS) - 1;
/// `g` is coarsened by this shift for the tie-break (1/48 of a cell).
const TIE_SHIFT: u32 = 12;
/// Largest `f` that fits above the tie bits (≈ 9e7 cells of path cost —
/// far beyond any grid a u32 index can hold in practice; saturating there
/// would only cost optimality, never completeness).
const F_MAX: u64 = (1 << (64 - TIE_BITS)) - 1;

/// Heap priority: `f` in the high bits, then (inverted) `g`, so that one
/// integer comparison orders by smaller `f`, then larger `g`. The tie-break
/// may saturate on very long paths; any tie order is still optimal.
#[inline(always)]
fn priority(f: u64, g: u64) -> u64 {
    (f.min(F_MAX) << TIE_BITS) | (TIE_MAX - (g >> TIE_SHIFT).min(TIE_MAX))
}

/// Why a search produced no path. Start/goal problems are reported, not
/// fixed: the caller decides whether to move a point to a free cell.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PlanError {
    #[error("start cell ({}, {}) is outside the {width}×{height} grid", .cell.x, .cell.y)]
    StartOffMap { cell: Cell, width: u32, height: u32 },
    #[error("goal cell ({}, {}) is outside the {width}×{height} grid", .cell.x, .cell.y)]
    GoalOffMap { cell: Cell, width: u32, height: u32 },
    #[error("start cell ({}, {}) is blocked", .0.x, .0.y)]
    StartBlocked(Cell),
    #[error("goal cell ({}, {}) is blocked", .0.x, .0.y)]
    GoalBlocked(Cell),
    #[error("no path: the goal is not reachable from the start ({expanded} cells searched)")]
    NoPath { expanded: usize },
    #[error("search budget exhausted after expanding {expanded} cells")]
    BudgetExhausted { expanded: usize },
}

/// A grid path from start to goal inclusive.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPath {
    /// Cells from the start to the goal, both included.
    pub cells: Vec<Cell>,
    /// Path cost in cells (straight 1, diagonal sqrt(2)).
    pub cost: f64,
    /// Nodes expanded (popped and closed) by the search.
    pub expanded: usize,
}

/// Open-list entry: the smaller [`priority`] pops first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Entry {
    priority: u64,
    index: u32,
}

/// An indexed 4-ary min-heap of [`Entry`]. Profiling showed the open list is
/// almost all of the search's time. Four children per node halves the depth;
/// picking the smallest child is written so the compiler can use conditional
/// moves; and `pos` (heap slot of every open cell) gives a real decrease-key,
/// so a cell whose cost improves is moved up instead of pushed again — on the
/// wall benchmark that removes more than half of all pops.
#[derive(Debug, Default)]
struct OpenList {
    v: Vec<Entry>,
    /// Heap slot per padded cell index; valid only for cells open in the
    /// current search (the workspace's stamp says which).
    pos: Vec<u32>,
}

impl OpenList {
    fn reset(&mut self, n: usize) {
        self.v.clear();
        if self.pos.len() < n {
            self.pos.resize(n, 0);
        }
    }

    /// Inserts a new entry (`open == false`) or lowers the priority of the
    /// cell's existing entry (`open == true`).
    #[inline(always)]
    fn push_or_decrease(&mut self, e: Entry, open: bool) {
        let v = &mut self.v;
        let pos = &mut self.pos;
        let mut hole = if open {
            pos[e.index as usize] as usize
        } else {
            v.push(e);
            v.len() - 1
        };
        while hole > 0 {
            let parent = (hole - 1) / 4;
            let pe = v[parent];
            if pe.priority <= e.priority {
                break;
            }
            v[hole] = pe;
            pos[pe.index as usize] = hole as u32;
            hole = parent;
        }
        v[hole] = e;
        pos[e.index as usize] = hole as u32;
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<Entry> {
        let v = &mut self.v;
        let pos = &mut self.pos;
        let last = v.pop()?;
        if v.is_empty() {
            return Some(last);
        }
        let top = v[0];
        let len = v.len();
        let mut hole = 0;
        loop {
            let c = 4 * hole + 1;
            if c >= len {
                break;
            }
            let end = (c + 4).min(len);
            let mut m = c;
            let mut mp = v[c].priority;
            for (k, e) in v.iter().enumerate().take(end).skip(c + 1) {
                let less = e.priority < mp;
                m = if less { k } else { m };
                mp = if less { e.priority } else { mp };
            }
            if mp >= last.priority {
                break;
            }
            let me = v[m];
            v[hole] = me;
            pos[me.index as usize] = hole as u32;
            hole = m;
        }
        v[hole] = last;
        pos[last.index as usize] = hole as u32;
        Some(top)
    }
}

/// Reusable memory for searches. Keep one per planner and pass it to every
/// search: after the first search on a grid size, searching allocates only
/// the returned path.
#[derive(Debug, Default)]
pub struct SearchWorkspace {
    /// Best known fixed-point cost from the start, valid where `stamp` says so.
    g: Vec<u64>,
    /// `2k` = open in search `k`, `2k + 1` = closed in search `k`, anything
    /// smaller = not seen in this search. Saves clearing the arrays.
    stamp: Vec<u32>,
    /// Index into [`OFFSETS`] of the move that reached the cell.
    parent: Vec<u8>,
    heap: OpenList,
    search: u32,
}

/// Move order: 4 straight (E, W, N, S), then 4 diagonal (NE, NW, SE, SW).
/// `dx, dy` per move; the padded index offset is `dx + dy × padded_width`.
const OFFSETS: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (-1, 1),
    (1, -1),
    (-1, -1),
];

impl SearchWorkspace {
    pub fn new() -> Self {
        Self::default()
    }

    /// Finds an optimal path from `start` to `goal`, expanding at most
    /// `budget` nodes (popping the goal counts as one).
    pub fn search(
        &mut self,
        grid: &Grid,
        start: Cell,
        goal: Cell,
        budget: usize,
    ) -> Result<GridPath, PlanError> {
        let (width, height) = (grid.width(), grid.height());
        if !grid.in_bounds(start) {
            return Err(PlanError::StartOffMap {
                cell: start,
                width,
                height,
            });
        }
        if !grid.in_bounds(goal) {
            return Err(PlanError::GoalOffMap {
                cell: goal,
                width,
                height,
            });
        }
        if grid.is_blocked(start) {
            return Err(PlanError::StartBlocked(start));
        }
        if grid.is_blocked(goal) {
            return Err(PlanError::GoalBlocked(goal));
        }
        if budget == 0 {
            return Err(PlanError::BudgetExhausted { expanded: 0 });
        }

        let (open, closed) = self.begin(grid.padded_cells().len());
        let cells = grid.padded_cells();
        let pw = grid.padded_width();
        let off: [isize; 8] = OFFSETS.map(|(dx, dy)| (dx + dy * pw as i64) as isize);
        let (gx, gy) = (goal.x as i64, goal.y as i64);
        let heuristic = |x: i64, y: i64| -> u64 {
            let dx = (x - gx).unsigned_abs();
            let dy = (y - gy).unsigned_abs();
            let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
            lo * DIAGONAL + (hi - lo) * STRAIGHT
        };

        let s = grid.padded_index(start);
        let t = grid.padded_index(goal);
        let g = &mut self.g[..];
        let stamp = &mut self.stamp[..];
        let parent = &mut self.parent[..];
        let heap = &mut self.heap;
        g[s] = 0;
        stamp[s] = open;
        heap.push_or_decrease(
            Entry {
                priority: priority(heuristic(start.x as i64, start.y as i64), 0),
                index: s as u32,
            },
            false,
        );

        let mut expanded = 0usize;
        while let Some(Entry { index, .. }) = heap.pop() {
            let i = index as usize;
            if expanded == budget {
                return Err(PlanError::BudgetExhausted { expanded });
            }
            stamp[i] = closed;
            expanded += 1;
            let ge = g[i];
            if i == t {
                return Ok(reconstruct(grid, parent, s, t, &off, expanded));
            }
            // Padded coordinates minus one = grid coordinates.
            let x = (i % pw) as i64 - 1;
            let y = (i / pw) as i64 - 1;

            // Straight moves; remember which are free for the diagonals.
            // (The relax step is written out in both loops on purpose: a
            // shared closure measured 25% slower on the 1000x1000 wall.)
            let mut free = [false; 4];
            for k in 0..4 {
                let j = (i as isize + off[k]) as usize;
                if cells[j] != 0 {
                    continue;
                }
                free[k] = true;
                let ng = ge + STRAIGHT;
                let sj = stamp[j];
                if sj == closed || (sj == open && g[j] <= ng) {
                    continue;
                }
                g[j] = ng;
                stamp[j] = open;
                parent[j] = k as u8;
                let (dx, dy) = OFFSETS[k];
                heap.push_or_decrease(
                    Entry {
                        priority: priority(ng + heuristic(x + dx, y + dy), ng),
                        index: j as u32,
                    },
                    sj == open,
                );
            }
            // Diagonals (k = 4..8): both orthogonal cells beside the move
            // must be free — no corner cutting.
            const SIDES: [(usize, usize); 4] = [(0, 2), (1, 2), (0, 3), (1, 3)];
            for (d, &(a, b)) in SIDES.iter().enumerate() {
                if !(free[a] && free[b]) {
                    continue;
                }
                let k = 4 + d;
                let j = (i as isize + off[k]) as usize;
                if cells[j] != 0 {
                    continue;
                }
                let ng = ge + DIAGONAL;
                let sj = stamp[j];
                if sj == closed || (sj == open && g[j] <= ng) {
                    continue;
                }
                g[j] = ng;
                stamp[j] = open;
                parent[j] = k as u8;
                let (dx, dy) = OFFSETS[k];
                heap.push_or_decrease(
                    Entry {
                        priority: priority(ng + heuristic(x + dx, y + dy), ng),
                        index: j as u32,
                    },
                    sj == open,
                );
            }
        }
        Err(PlanError::NoPath { expanded })
    }

    /// Sizes the arrays and starts a new generation; returns its open and
    /// closed stamps.
    fn begin(&mut self, n: usize) -> (u32, u32) {
        if self.g.len() < n {
            self.g.resize(n, 0);
            self.stamp.resize(n, 0);
            self.parent.resize(n, 0);
        }
        self.heap.reset(n);
        if self.search >= u32::MAX / 2 - 1 {
            // Stamps would wrap: forget everything once every 2³¹ searches.
            self.stamp.fill(0);
            self.search = 0;
        }
        self.search += 1;
        (2 * self.search, 2 * self.search + 1)
    }
}

/// Walks the parent moves back from the goal and counts straight and diagonal
/// moves for an exact `f64` cost.
fn reconstruct(
    grid: &Grid,
    parent: &[u8],
    s: usize,
    t: usize,
    off: &[isize; 8],
    expanded: usize,
) -> GridPath {
    let mut cells = Vec::new();
    let (mut straight, mut diagonal) = (0u64, 0u64);
    let mut i = t;
    cells.push(grid.cell_of_padded(i));
    while i != s {
        let k = parent[i] as usize;
        if k < 4 {
            straight += 1;
        } else {
            diagonal += 1;
        }
        i = (i as isize - off[k]) as usize;
        cells.push(grid.cell_of_padded(i));
    }
    cells.reverse();
    GridPath {
        cells,
        cost: straight as f64 + diagonal as f64 * std::f64::consts::SQRT_2,
        expanded,
    }
}

/// One-off search with a fresh workspace. Prefer [`SearchWorkspace::search`]
/// when planning repeatedly.
pub fn astar(grid: &Grid, start: Cell, goal: Cell, budget: usize) -> Result<GridPath, PlanError> {
    SearchWorkspace::new().search(grid, start, goal, budget)
}

/// Cost of a cell path (straight 1, diagonal sqrt(2)); `None` if two
/// consecutive cells are not neighbours or a diagonal cuts a corner, so tests
/// and tools can check a path independently of the search.
pub fn path_cost(grid: &Grid, cells: &[Cell]) -> Option<f64> {
    let mut cost = 0.0;
    for w in cells.windows(2) {
        let (a, b) = (w[0], w[1]);
        if grid.is_blocked(a) || grid.is_blocked(b) {
            return None;
        }
        let dx = i64::from(b.x) - i64::from(a.x);
        let dy = i64::from(b.y) - i64::from(a.y);
        match (dx.abs(), dy.abs()) {
            (1, 0) | (0, 1) => cost += 1.0,
            (1, 1) => {
                let (ax, ay) = (i64::from(a.x), i64::from(a.y));
                if grid.is_blocked_i(ax + dx, ay) || grid.is_blocked_i(ax, ay + dy) {
                    return None;
                }
                cost += std::f64::consts::SQRT_2;
            }
            _ => return None,
        }
    }
    Some(cost)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walled(w: u32, h: u32, wall_x: u32, gap_y: Option<u32>) -> Grid {
        let mut g = Grid::new(w, h);
        for y in 0..h {
            if Some(y) != gap_y {
                g.set_blocked(Cell::new(wall_x, y), true);
            }
        }
        g
    }

    #[test]
    fn open_grid_paths_are_octile_optimal() {
        let g = Grid::new(20, 10);
        let p = astar(&g, Cell::new(0, 0), Cell::new(19, 9), usize::MAX).expect("path");
        let expect = 10.0 + 9.0 * std::f64::consts::SQRT_2;
        assert!((p.cost - expect).abs() < 1e-9, "{}", p.cost);
        assert_eq!(path_cost(&g, &p.cells), Some(p.cost));
        // Tie-breaking towards larger g keeps the search on the optimal line.
        assert!(p.expanded <= 40, "expanded {}", p.expanded);
        let same = astar(&g, Cell::new(3, 3), Cell::new(3, 3), 1).expect("trivial");
        assert_eq!(same.cells, vec![Cell::new(3, 3)]);
        assert_eq!(same.cost, 0.0);
    }

    #[test]
    fn wall_with_gap_is_routed_through_the_gap() {
        let g = walled(10, 10, 5, Some(9));
        let p = astar(&g, Cell::new(0, 0), Cell::new(9, 0), usize::MAX).expect("path");
        assert!(p.cells.contains(&Cell::new(5, 9)));
        assert_eq!(path_cost(&g, &p.cells), Some(p.cost));
    }

    #[test]
    fn blocked_and_off_map_endpoints_are_errors() {
        let g = walled(10, 10, 5, None);
        let r = astar(&g, Cell::new(5, 3), Cell::new(0, 0), 100);
        assert_eq!(r, Err(PlanError::StartBlocked(Cell::new(5, 3))));
        let r = astar(&g, Cell::new(0, 0), Cell::new(5, 3), 100);
        assert_eq!(r, Err(PlanError::GoalBlocked(Cell::new(5, 3))));
        let r = astar(&g, Cell::new(10, 0), Cell::new(0, 0), 100);
        assert!(matches!(r, Err(PlanError::StartOffMap { .. })));
        let r = astar(&g, Cell::new(0, 0), Cell::new(0, 10), 100);
        assert!(matches!(r, Err(PlanError::GoalOffMap { .. })));
    }

    #[test]
    fn unreachable_goal_is_no_path_after_flooding_its_side() {
        let g = walled(10, 10, 5, None);
        let r = astar(&g, Cell::new(0, 0), Cell::new(9, 9), usize::MAX);
        assert_eq!(r, Err(PlanError::NoPath { expanded: 50 }));
    }

    #[test]
    fn budget_is_counted_in_expanded_nodes() {
        let g = walled(10, 10, 5, Some(9));
        let full = astar(&g, Cell::new(0, 0), Cell::new(9, 0), usize::MAX).expect("path");
        let r = astar(&g, Cell::new(0, 0), Cell::new(9, 0), full.expanded - 1);
        assert_eq!(
            r,
            Err(PlanError::BudgetExhausted {
                expanded: full.expanded - 1
            })
        );
        let ok = astar(&g, Cell::new(0, 0), Cell::new(9, 0), full.expanded).expect("enough");
        assert_eq!(ok.cost, full.cost);
    }

    #[test]
    fn diagonal_moves_never_cut_corners() {
        // Two blocked cells touching only at a corner: the diagonal between
        // the free cells beside them is forbidden, so the path goes round.
        let mut g = Grid::new(2, 2);
        g.set_blocked(Cell::new(1, 0), true);
        g.set_blocked(Cell::new(0, 1), true);
        let r = astar(&g, Cell::new(0, 0), Cell::new(1, 1), usize::MAX);
        assert_eq!(r, Err(PlanError::NoPath { expanded: 1 }));
        // One blocked cell beside a diagonal: the path takes two straight moves.
        let mut g = Grid::new(2, 2);
        g.set_blocked(Cell::new(1, 0), true);
        let p = astar(&g, Cell::new(0, 0), Cell::new(1, 1), usize::MAX).expect("path");
        assert_eq!(p.cost, 2.0);
        assert_eq!(p.cells.len(), 3);
    }

    #[test]
    fn workspace_reuse_gives_identical_results() {
        let g = walled(30, 30, 15, Some(2));
        let mut ws = SearchWorkspace::new();
        let a = ws.search(&g, Cell::new(0, 29), Cell::new(29, 29), usize::MAX);
        let _ = ws.search(&g, Cell::new(29, 0), Cell::new(0, 0), usize::MAX);
        let b = ws.search(&g, Cell::new(0, 29), Cell::new(29, 29), usize::MAX);
        assert_eq!(a, b);
        // A bigger grid after a smaller one grows the arrays.
        let big = Grid::new(60, 60);
        let c = ws
            .search(&big, Cell::new(0, 0), Cell::new(59, 59), usize::MAX)
            .expect("path");
        assert!((c.cost - 59.0 * std::f64::consts::SQRT_2).abs() < 1e-9);
    }
}
