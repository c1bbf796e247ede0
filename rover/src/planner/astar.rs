//! Optimal 8-connected A* on a [`Grid`]: straight moves cost 1, diagonal
//! moves sqrt(2), and a diagonal move is allowed only when both orthogonal
//! cells beside it are free (no corner cutting — the Moving AI rule, and what
//! keeps a rover from clipping the corner of a no-go zone).
//!
//! Speed matters because the controller re-plans during a run. The search
//! reads the grid's padded byte map (its blocked border removes bounds
//! checks) and keeps its own per-cell state in 16-byte nodes grouped in
//! 16×16-cell tiles of 4 KiB, so the eight neighbours of a cell almost always
//! share its tile. Tiles get a slot in a pool only when the search first
//! reaches them: measuring the open grids showed that a node array sized to
//! the whole grid made a cold search (a fresh workspace) pay for mapping and
//! clearing memory it never used — 3.9× the `pathfinding` crate on the open
//! 1000×1000 grid, whose hash map holds only what it visits. The best
//! successor of each expansion skips the open list when it is still the best
//! open node, which on open ground is nearly every step (see `pending`).
//! Node state is
//! reused between searches through a generation stamp instead of clearing.
//! Costs are fixed-point integers (see [`STRAIGHT`]), so priority ties are
//! exact and can be broken towards the larger `g` — which on open ground
//! walks straight down the optimal line instead of flooding the plateau of
//! equal-`f` cells. The reported cost is recomputed in `f64` from the path's
//! move counts. The budget counts expanded nodes, not time, so a plan is
//! reproducible on any machine.

use super::grid::{Cell, Grid};

/// Fixed-point cost of a straight move. 195025/275807 is a continued-fraction
/// convergent of sqrt(2): the best rational approximation of its size, off
/// by 9e-12 relative, so integer-optimal paths are also real-optimal to far
/// better than the 1e-4 the benchmarks publish.
pub(super) const STRAIGHT: u64 = 195_025;
/// Fixed-point cost of a diagonal move (≈ sqrt(2) × [`STRAIGHT`]).
pub(super) const DIAGONAL: u64 = 275_807;
/// Low bits of the heap priority that hold the tie-break.
const TIE_BITS: u32 = 20;
const TIE_MAX: u64 = (1 << TIE_BITS) - 1;
/// `g` is coarsened by this shift for the tie-break (1/48 of a cell).
const TIE_SHIFT: u32 = 12;
/// Largest `f` that fits above the tie bits (≈ 9e7 cells of path cost —
/// far beyond any grid a u32 index can hold in practice; saturating there
/// would only cost optimality, never completeness).
const F_MAX: u64 = (1 << (64 - TIE_BITS)) - 1;

/// Side of a node tile is `1 << TILE_SHIFT` cells: 16×16 nodes of 16 bytes
/// are exactly one 4 KiB page.
pub(super) const TILE_SHIFT: usize = 4;
pub(super) const TILE_MASK: usize = (1 << TILE_SHIFT) - 1;

/// Tiles the pool has room for after a reset (4 MiB of nodes).
const RESERVED_TILES: usize = 1024;

/// Heap priority: `f` in the high bits, then (inverted) `g`, so that one
/// integer comparison orders by smaller `f`, then larger `g`. The tie-break
/// may saturate on very long paths; any tie order is still optimal.
#[inline(always)]
pub(super) fn priority(f: u64, g: u64) -> u64 {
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
    /// The work the search did, in the units its budget counts: nodes
    /// expanded (popped and closed) by plain A*; for the jump-point search
    /// the product runs, expanded jump points plus 64-cell words its line
    /// scans read (see `jps.rs`).
    pub expanded: usize,
}

/// Per-cell search state, `[g, meta]`: `g` is the best known fixed-point
/// cost from the start; `meta` holds the stamp (`2k` = open in search `k`,
/// `2k + 1` = closed, anything smaller = not seen in this search) shifted
/// left by 3 above the index into [`OFFSETS`] of the move that reached the
/// cell, and in its high 32 bits the cell's heap slot while it is open.
/// An array of `u64` pairs so that `vec![…; n]` allocates zeroed memory.
pub(super) type Node = [u64; 2];

#[inline(always)]
pub(super) fn stamp_of(n: &Node) -> u32 {
    (n[1] as u32) >> 3
}

#[inline(always)]
fn set_pos(n: &mut Node, pos: usize) {
    n[1] = (n[1] & 0xFFFF_FFFF) | ((pos as u64) << 32);
}

#[inline(always)]
fn pos_of(n: &Node) -> usize {
    (n[1] >> 32) as usize
}

/// Open-list entry: the smaller [`priority`] pops first. `cell` is the
/// grid's padded index, `node` the tiled index of the cell's [`Node`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Entry {
    pub(super) priority: u64,
    pub(super) cell: u32,
    pub(super) node: u32,
}

/// An indexed 4-ary min-heap of [`Entry`]. Profiling showed the open list is
/// most of the search's time on flooded grids. Four children per node halves
/// the depth; picking the smallest child is written so the compiler can use
/// conditional moves; and the heap slot kept in every open node gives a real
/// decrease-key, so a cell whose cost improves is moved up instead of pushed
/// again — on the wall benchmark that removes more than half of all pops.
#[derive(Debug, Default)]
pub(super) struct OpenList {
    pub(super) v: Vec<Entry>,
}

impl OpenList {
    /// Inserts a new entry (`open == false`) or lowers the priority of the
    /// cell's existing entry (`open == true`).
    #[inline(always)]
    pub(super) fn push_or_decrease(&mut self, nodes: &mut [Node], e: Entry, open: bool) {
        let v = &mut self.v;
        let mut hole = if open {
            pos_of(&nodes[e.node as usize])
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
            set_pos(&mut nodes[pe.node as usize], hole);
            hole = parent;
        }
        v[hole] = e;
        set_pos(&mut nodes[e.node as usize], hole);
    }

    #[inline(always)]
    pub(super) fn pop(&mut self, nodes: &mut [Node]) -> Option<Entry> {
        let v = &mut self.v;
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
            set_pos(&mut nodes[me.node as usize], hole);
            hole = m;
        }
        v[hole] = last;
        set_pos(&mut nodes[last.node as usize], hole);
        Some(top)
    }
}

/// Where the nodes live: 16×16-cell tiles, each given a 4 KiB slot of
/// the pool the first time the search reaches it, in the order it reaches
/// them. A search therefore allocates and clears only the tiles it visits
/// (a cold search on a 16-million-cell grid that walks one diagonal touches a
/// few hundred KiB, not the 256 MiB a node per cell would take), the tiles of
/// one path sit next to each other in memory, and a reused workspace keeps
/// its tiles where they were. `dir` holds, per tile of the grid, 1 + its
/// slot (0: not reached since the layout was last reset).
///
/// A reused tile is cleared, whole, the first time a search reaches it
/// (`renew`): 4 KiB written in one sweep instead of its stale node lines
/// read one cache miss at a time. Measured on the 1000×1000 random grid,
/// the jump-point search spent a third of its time on those misses: its
/// jump points are scattered, so nearly every node it first touches in a
/// search sat in a line last used by the search before.
#[derive(Debug, Default)]
pub(super) struct Tiles {
    dir: Vec<u32>,
    /// Tiles per row of the layout `dir` is for.
    across: usize,
    /// Padded coordinates of each slot's top-left cell.
    origin: Vec<(u32, u32)>,
    /// Per slot, the search that last cleared it.
    cleared: Vec<u32>,
    /// The search running now (set by [`SearchWorkspace::begin`]).
    current: u32,
    pub(super) pool: Vec<Node>,
}

impl Tiles {
    /// Makes `dir` fit `grid`'s padded size. Returns true when the layout
    /// was reset (every tile forgotten, the pool emptied), which the caller
    /// must treat as fresh, zeroed node state.
    fn fit(&mut self, grid: &Grid, reserve_tiles: usize) -> bool {
        let pw = grid.padded_width();
        let ph = grid.padded_cells().len() / pw;
        let across = pw.div_ceil(1 << TILE_SHIFT);
        let n = across * ph.div_ceil(1 << TILE_SHIFT);
        if across == self.across && n == self.dir.len() {
            return false;
        }
        self.reset(across, n, reserve_tiles);
        true
    }

    fn reset(&mut self, across: usize, n: usize, reserve_tiles: usize) {
        if self.dir.capacity() < n {
            // Fresh zeroed memory: the system maps it lazily, so a search
            // pays only for the directory pages it touches.
            self.dir = vec![0; n];
        } else {
            self.dir.clear();
            self.dir.resize(n, 0);
        }
        self.across = across;
        self.origin.clear();
        self.cleared.clear();
        self.pool.clear();
        // Room for the first tiles without copying the pool as it grows
        // (reserved, not touched: a search still pays only for what it
        // reaches).
        self.pool.reserve(n.min(reserve_tiles) << (2 * TILE_SHIFT));
    }

    /// Node index of padded cell `(px, py)`, giving its tile a zeroed slot
    /// if no search has reached the tile yet, and clearing it if this
    /// search has not.
    #[inline(always)]
    pub(super) fn node(&mut self, px: usize, py: usize) -> usize {
        let t = (py >> TILE_SHIFT) * self.across + (px >> TILE_SHIFT);
        let mut slot = self.dir[t];
        if slot == 0 {
            slot = self.add_tile(t, px, py);
        } else if self.cleared[slot as usize - 1] != self.current {
            self.renew(slot as usize - 1);
        }
        (((slot - 1) as usize) << (2 * TILE_SHIFT))
            | ((py & TILE_MASK) << TILE_SHIFT)
            | (px & TILE_MASK)
    }

    /// Gives tile `t` (holding padded cell `px, py`) the next slot, zeroed.
    /// Out of line: it runs once per tile, the look-up once per neighbour.
    #[cold]
    #[inline(never)]
    fn add_tile(&mut self, t: usize, px: usize, py: usize) -> u32 {
        self.pool
            .resize(self.pool.len() + (1 << (2 * TILE_SHIFT)), [0, 0]);
        self.origin
            .push(((px & !TILE_MASK) as u32, (py & !TILE_MASK) as u32));
        self.cleared.push(self.current);
        let slot = self.origin.len() as u32;
        self.dir[t] = slot;
        slot
    }

    /// Zeroes slot `slot` for the current search (its nodes then read as
    /// not seen, as a stale stamp would).
    #[cold]
    #[inline(never)]
    fn renew(&mut self, slot: usize) {
        let n = 1 << (2 * TILE_SHIFT);
        self.pool[slot * n..(slot + 1) * n].fill([0, 0]);
        self.cleared[slot] = self.current;
    }

    /// Node index of a cell whose tile the search has reached.
    pub(super) fn reached(&self, px: usize, py: usize) -> usize {
        let slot = self.dir[(py >> TILE_SHIFT) * self.across + (px >> TILE_SHIFT)] as usize;
        debug_assert!(slot > 0, "tile of ({px}, {py}) not reached");
        ((slot - 1) << (2 * TILE_SHIFT)) | ((py & TILE_MASK) << TILE_SHIFT) | (px & TILE_MASK)
    }

    /// Padded coordinates of node `n`.
    #[inline(always)]
    pub(super) fn coords(&self, n: usize) -> (usize, usize) {
        let (ox, oy) = self.origin[n >> (2 * TILE_SHIFT)];
        (
            ox as usize | (n & TILE_MASK),
            oy as usize | ((n >> TILE_SHIFT) & TILE_MASK),
        )
    }
}

/// Reusable memory for searches. Keep one per planner and pass it to every
/// search: after the first search on a grid size, searching allocates only
/// the returned path (and the tiles of cells no earlier search reached).
#[derive(Debug, Default)]
pub struct SearchWorkspace {
    pub(super) tiles: Tiles,
    pub(super) heap: OpenList,
    search: u32,
}

/// Move order: 4 straight (E, W, N, S), then 4 diagonal (NE, NW, SE, SW).
/// `dx, dy` per move; the padded index offset is `dx + dy × padded_width`.
pub(super) const OFFSETS: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (-1, 1),
    (1, -1),
    (-1, -1),
];

/// [`OFFSETS`] as node index offsets within one tile.
const NODE_OFFSETS: [isize; 8] = {
    let mut o = [0isize; 8];
    let mut k = 0;
    while k < 8 {
        o[k] = (OFFSETS[k].0 + (OFFSETS[k].1 << TILE_SHIFT)) as isize;
        k += 1;
    }
    o
};

/// Stamps live in 29 bits of [`Node`]'s meta word.
const STAMP_LIMIT: u32 = (1 << 28) - 1;

impl SearchWorkspace {
    pub fn new() -> Self {
        Self::default()
    }

    /// Plain A*: finds an optimal path from `start` to `goal`, expanding at
    /// most `budget` nodes (popping the goal counts as one). The product
    /// plans with [`SearchWorkspace::search`] (jump-point search, `jps.rs`);
    /// this is the reference it is tested against, and `expanded` here
    /// counts cells.
    pub fn search_astar(
        &mut self,
        grid: &Grid,
        start: Cell,
        goal: Cell,
        budget: usize,
    ) -> Result<GridPath, PlanError> {
        check_endpoints(grid, start, goal, budget)?;
        let (open, closed) = self.begin(grid, RESERVED_TILES);
        let cells = grid.padded_cells();
        let pw = grid.padded_width();
        let off: [isize; 8] = OFFSETS.map(|(dx, dy)| (dx + dy * pw as i64) as isize);
        // Padded coordinates throughout: grid coordinates plus one.
        let (gx, gy) = (i64::from(goal.x) + 1, i64::from(goal.y) + 1);
        let heuristic = |x: i64, y: i64| -> u64 {
            let dx = (x - gx).unsigned_abs();
            let dy = (y - gy).unsigned_abs();
            let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
            lo * DIAGONAL + (hi - lo) * STRAIGHT
        };

        let s = grid.padded_index(start);
        let t = grid.padded_index(goal);
        let (sx, sy) = (start.x as usize + 1, start.y as usize + 1);
        let tiles = &mut self.tiles;
        let heap = &mut self.heap;
        let sn = tiles.node(sx, sy);
        tiles.pool[sn] = [0, u64::from(open << 3)];
        // The best successor of the node just expanded waits here instead of
        // going through the heap: when it is still the best open node (on
        // open ground almost always: the next cell on the optimal line) it
        // is expanded next with no push and no pop. It is compared with the
        // heap's top by the same priority, so the search order, and with it
        // optimality, is that of plain A*. Its node is open but has no heap
        // slot; nothing can lower its cost before it is expanded or pushed,
        // since that happens at the very next selection.
        let mut pending = Some(Entry {
            priority: priority(heuristic(sx as i64, sy as i64), 0),
            cell: s as u32,
            node: sn as u32,
        });

        // Relaxes move `k` from the node being expanded (cost so far `ge`,
        // padded cell `i`, coordinates `px, py`) into padded cell `j`.
        // (A macro, not a closure: a shared closure measured 25% slower on
        // the 1000x1000 wall.)
        macro_rules! relax {
            ($k:expr, $j:expr, $step:expr, $ge:expr, $px:expr, $py:expr, $node:expr, $inner:expr) => {{
                let (dx, dy) = OFFSETS[$k];
                let (nx, ny) = (($px as i64 + dx) as usize, ($py as i64 + dy) as usize);
                // Inside a tile's border ring all eight neighbours share
                // its slot (most expansions): no directory look-up.
                let nj = if $inner {
                    ($node as isize + NODE_OFFSETS[$k]) as usize
                } else {
                    tiles.node(nx, ny)
                };
                let ng = $ge + $step;
                let n = &mut tiles.pool[nj];
                let sj = stamp_of(n);
                if !(sj == closed || (sj == open && n[0] <= ng)) {
                    n[0] = ng;
                    n[1] = (n[1] & !0xFFFF_FFFF) | u64::from((open << 3) | $k as u32);
                    let e = Entry {
                        priority: priority(ng + heuristic(nx as i64, ny as i64), ng),
                        cell: $j as u32,
                        node: nj as u32,
                    };
                    if sj == open {
                        heap.push_or_decrease(&mut tiles.pool, e, true);
                    } else {
                        match pending {
                            None => pending = Some(e),
                            Some(p) if e.priority < p.priority => {
                                heap.push_or_decrease(&mut tiles.pool, p, false);
                                pending = Some(e);
                            }
                            Some(_) => heap.push_or_decrease(&mut tiles.pool, e, false),
                        }
                    }
                }
            }};
        }

        let mut expanded = 0usize;
        loop {
            let next = match pending.take() {
                Some(p) if heap.v.first().is_none_or(|top| p.priority <= top.priority) => p,
                Some(p) => {
                    heap.push_or_decrease(&mut tiles.pool, p, false);
                    heap.pop(&mut tiles.pool).expect("just pushed")
                }
                None => match heap.pop(&mut tiles.pool) {
                    Some(e) => e,
                    None => break,
                },
            };
            let Entry { cell, node, .. } = next;
            let i = cell as usize;
            if expanded == budget {
                return Err(PlanError::BudgetExhausted { expanded });
            }
            let here = &mut tiles.pool[node as usize];
            here[1] = u64::from((closed << 3) | (here[1] as u32 & 7));
            let ge = here[0];
            expanded += 1;
            if i == t {
                return Ok(reconstruct(grid, tiles, s, t, expanded));
            }
            let (px, py) = tiles.coords(node as usize);
            let (tx, ty) = (px & TILE_MASK, py & TILE_MASK);
            let inner = tx != 0 && tx != TILE_MASK && ty != 0 && ty != TILE_MASK;

            // Straight moves; remember which are free for the diagonals.
            let mut free = [false; 4];
            for k in 0..4 {
                let j = (i as isize + off[k]) as usize;
                if cells[j] != 0 {
                    continue;
                }
                free[k] = true;
                relax!(k, j, STRAIGHT, ge, px, py, node, inner);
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
                relax!(k, j, DIAGONAL, ge, px, py, node, inner);
            }
        }
        Err(PlanError::NoPath { expanded })
    }

    /// Fits the tile layout to `grid` and starts a new generation; returns
    /// its open and closed stamps.
    pub(super) fn begin(&mut self, grid: &Grid, reserve_tiles: usize) -> (u32, u32) {
        if self.tiles.fit(grid, reserve_tiles) || self.search >= STAMP_LIMIT / 2 - 1 {
            // Fresh node state; stamps restart with it (every 2^27 searches
            // they would wrap).
            if self.search >= STAMP_LIMIT / 2 - 1 {
                let (across, n) = (self.tiles.across, self.tiles.dir.len());
                self.tiles.reset(across, n, reserve_tiles);
            }
            self.search = 0;
        }
        self.heap.v.clear();
        self.search += 1;
        self.tiles.current = self.search;
        (2 * self.search, 2 * self.search + 1)
    }
}

/// The errors every search reports before searching: an end off the map or
/// blocked (in that order: start off, goal off, start blocked, goal
/// blocked), then a zero budget.
pub(super) fn check_endpoints(
    grid: &Grid,
    start: Cell,
    goal: Cell,
    budget: usize,
) -> Result<(), PlanError> {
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
    Ok(())
}

/// Walks the parent moves back from the goal and counts straight and diagonal
/// moves for an exact `f64` cost.
fn reconstruct(grid: &Grid, tiles: &Tiles, s: usize, t: usize, expanded: usize) -> GridPath {
    let pw = grid.padded_width();
    let (mut px, mut py) = (t % pw, t / pw);
    let mut cells = Vec::new();
    let (mut straight, mut diagonal) = (0u64, 0u64);
    let mut i = t;
    // Padded coordinates minus one = grid coordinates.
    cells.push(Cell::new(px as u32 - 1, py as u32 - 1));
    while i != s {
        let k = (tiles.pool[tiles.reached(px, py)][1] & 7) as usize;
        if k < 4 {
            straight += 1;
        } else {
            diagonal += 1;
        }
        let (dx, dy) = OFFSETS[k];
        (px, py) = ((px as i64 - dx) as usize, (py as i64 - dy) as usize);
        i = py * pw + px;
        cells.push(Cell::new(px as u32 - 1, py as u32 - 1));
    }
    cells.reverse();
    GridPath {
        cells,
        cost: straight as f64 + diagonal as f64 * std::f64::consts::SQRT_2,
        expanded,
    }
}

/// One-off plain A* with a fresh workspace (the reference; the product
/// plans with [`SearchWorkspace::search`], see [`crate::planner::jps`]).
/// Prefer [`SearchWorkspace::search_astar`] when searching repeatedly.
pub fn astar(grid: &Grid, start: Cell, goal: Cell, budget: usize) -> Result<GridPath, PlanError> {
    SearchWorkspace::new().search_astar(grid, start, goal, budget)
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

    /// Optimal cost by the `pathfinding` crate's Dijkstra (same moves, same
    /// corner rule), from the path's move counts.
    fn reference_cost(g: &Grid, start: Cell, goal: Cell) -> Option<f64> {
        let free = |x: i64, y: i64| !g.is_blocked_i(x, y);
        let (path, _) = pathfinding::directed::dijkstra::dijkstra(
            &(i64::from(start.x), i64::from(start.y)),
            |&(x, y)| {
                OFFSETS
                    .iter()
                    .filter(move |&&(dx, dy)| {
                        free(x + dx, y + dy)
                            && (dx == 0 || dy == 0 || (free(x + dx, y) && free(x, y + dy)))
                    })
                    .map(move |&(dx, dy)| {
                        (
                            (x + dx, y + dy),
                            if dx != 0 && dy != 0 {
                                1_414_214u64
                            } else {
                                1_000_000
                            },
                        )
                    })
                    .collect::<Vec<_>>()
            },
            |&(x, y)| (x, y) == (i64::from(goal.x), i64::from(goal.y)),
        )?;
        Some(
            path.windows(2)
                .map(|w| {
                    if w[0].0 != w[1].0 && w[0].1 != w[1].1 {
                        std::f64::consts::SQRT_2
                    } else {
                        1.0
                    }
                })
                .sum(),
        )
    }

    /// The benchmark's shapes (open, wall with a gap, 20 % random), small,
    /// on sizes that do and do not fill whole 16×16 node tiles, including
    /// one-cell-wide strips: the same optimal cost as an independent
    /// Dijkstra, with one workspace reused across all of them.
    #[test]
    fn costs_match_an_independent_dijkstra_on_benchmark_shapes() {
        let mut ws = SearchWorkspace::new();
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for (w, h) in [(1, 40), (40, 1), (16, 16), (17, 31), (64, 20), (90, 77)] {
            let mut cases = vec![Grid::new(w, h)];
            if w > 2 {
                cases.push(walled(w, h, w / 2, Some(h.saturating_sub(2))));
            }
            let mut r = Grid::new(w, h);
            for y in 0..h {
                for x in 0..w {
                    r.set_blocked(Cell::new(x, y), rnd() < u64::MAX / 5);
                }
            }
            cases.push(r);
            for mut g in cases {
                let (s, t) = (Cell::new(0, 0), Cell::new(w - 1, h - 1));
                g.set_blocked(s, false);
                g.set_blocked(t, false);
                let want = reference_cost(&g, s, t);
                let got = ws.search_astar(&g, s, t, usize::MAX);
                match (&got, want) {
                    (Ok(p), Some(c)) => {
                        assert!((p.cost - c).abs() < 1e-9, "{w}x{h}: {} vs {c}", p.cost);
                        let check = path_cost(&g, &p.cells).expect("a legal path");
                        assert!((check - p.cost).abs() < 1e-9, "{w}x{h}: {check}");
                    }
                    (Err(PlanError::NoPath { .. }), None) => {}
                    _ => panic!("{w}x{h}: ours {got:?}, reference {want:?}"),
                }
            }
        }
    }

    #[test]
    fn workspace_reuse_gives_identical_results() {
        let g = walled(30, 30, 15, Some(2));
        let mut ws = SearchWorkspace::new();
        let a = ws.search_astar(&g, Cell::new(0, 29), Cell::new(29, 29), usize::MAX);
        let _ = ws.search_astar(&g, Cell::new(29, 0), Cell::new(0, 0), usize::MAX);
        let b = ws.search_astar(&g, Cell::new(0, 29), Cell::new(29, 29), usize::MAX);
        assert_eq!(a, b);
        // A bigger grid after a smaller one grows the arrays.
        let big = Grid::new(60, 60);
        let c = ws
            .search_astar(&big, Cell::new(0, 0), Cell::new(59, 59), usize::MAX)
            .expect("path");
        assert!((c.cost - 59.0 * std::f64::consts::SQRT_2).abs() < 1e-9);
    }
}
