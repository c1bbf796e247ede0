//! Jump-point search: the planner the product runs ([`SearchWorkspace::search`]).
//!
//! Why: the grid is uniform-cost (a cell is free or blocked; straight moves
//! cost 1, diagonals sqrt(2), no corner cutting — the rules of `astar.rs`),
//! and on such a grid most optimal paths are interchangeable: plain A*
//! spends its time putting cells on the open list that only lead to another
//! ordering of the same moves. Jump-point search (Harabor and Grastien) keeps
//! A*'s open list only for *jump points* — the cells where an optimal path
//! may have to turn — and crosses the ground between them with line scans.
//! It returns the same optimal cost as plain A* (the tests check it against
//! plain A* on thousands of seeded grids and against the Moving AI arena's
//! independently computed lengths), with far fewer open-list operations: on
//! the wall and open benchmark grids it expands a few hundred jump points
//! where A* expands up to millions of cells.
//!
//! The rules, for the no-corner-cutting moves (a diagonal needs both
//! orthogonal cells beside it free; then a diagonal move never has forced
//! neighbours):
//!
//! - A straight scan stops at a cell when a wall beside the line ends there:
//!   moving east, `(x, y±1)` is free and `(x-1, y±1)` is blocked (the cell
//!   beside it can then be reached optimally only through `(x, y)`). That
//!   cell is a jump point; expanding it continues east and turns towards
//!   each such side, straight and diagonally. A scan that meets a blocked
//!   cell first is a dead end.
//! - A diagonal scan steps while the move is legal and stops at a cell from
//!   which one of its two straight component scans finds a jump point (or
//!   the goal). Expanding it continues in its diagonal and both components.
//! - The goal is a jump point wherever a scan meets it; the start expands in
//!   all eight directions.
//!
//! Straight scans read the grid's bit rows and bit columns
//! ([`super::grid::BitLines`]): one 64-bit word tells, for 64 cells at once,
//! which are blocked or have a wall ending beside them, and the per-word
//! summary bits skip 4096 cells at a time where nothing can stop a scan.
//! The node state, open list, tiles, fixed-point costs and tie-break are
//! plain A*'s (`astar.rs`), shared through the same [`SearchWorkspace`]
//! (the entry's `cell` carries the parent); a node's parent is the jump point
//! it was reached from, and the returned path fills in every cell between
//! jump points, so [`GridPath::cells`] is the full 8-connected cell path
//! exactly as plain A* returns it (possibly a different path of the same
//! cost).
//!
//! The budget counts *work units*: one per expanded jump point and one per
//! 64-bit word (a word of bits, or a summary word) a line scan reads. Every
//! scan reads at least one word, and each diagonal step makes two scans, so
//! the time of a search is bounded by a constant times its units; the
//! budget is checked before every expansion, after every scan from a jump
//! point and after every diagonal step, so a search stops within one
//! straight scan of spending it
//! ([`PlanError::BudgetExhausted`] reports the units spent). A unit takes
//! less time than an A* expansion (about 35 ns against 110 ns on the
//! 1000×1000 random grid), but the counts are not A*'s: on open ground and
//! walls JPS spends thousands of units where A* expands millions of cells
//! (4000×4000 wall: 18 000 against 8 million), on the zone map of
//! `bench_planner` a quarter (2.0 million against 8.6 million), and on a
//! 20 % random grid about twice as many (1000×1000: 580 000 against
//! 290 000). The controller's `budget_nodes` are these units.

use super::astar::{
    check_endpoints, priority, stamp_of, Entry, GridPath, PlanError, SearchWorkspace, Tiles,
    DIAGONAL, OFFSETS, STRAIGHT,
};
use super::grid::{BitLines, Cell, Grid};

/// Tiles the node pool reserves after a layout reset. Jump points are
/// sparse, so a small reserve (64 KiB) that grows on demand keeps a cold
/// search from mapping memory it will not use.
const RESERVED_TILES: usize = 16;

/// Line scans. A scan runs along line `l` (a padded row of the bit rows, or
/// a padded column of the bit columns) with its two neighbour lines as the
/// sides; it stops at the first position that is blocked, where a side
/// cell is free but the side cell one step back is blocked, or that is the
/// goal. The grid's blocked border guarantees a stop on every line, and
/// scans only run on inner lines, so the sides always exist.
impl BitLines {
    /// Whether position `i` of line `l` is blocked.
    #[inline(always)]
    fn blocked(&self, l: usize, i: usize) -> bool {
        self.words[l * self.wpl + (i >> 6)] >> (i & 63) & 1 != 0
    }

    /// Stop bits of word `w` of line `l` scanning towards higher positions,
    /// and the line's own word.
    #[inline(always)]
    fn stops_up(&self, l: usize, w: usize) -> (u64, u64) {
        let wpl = self.wpl;
        let c = l * wpl + w;
        let (a, b, own) = (self.words[c - wpl], self.words[c + wpl], self.words[c]);
        let (ca, cb) = if w > 0 {
            (self.words[c - wpl - 1] >> 63, self.words[c + wpl - 1] >> 63)
        } else {
            (0, 0)
        };
        (own | (((a << 1) | ca) & !a) | (((b << 1) | cb) & !b), own)
    }

    /// Stop bits of word `w` of line `l` scanning towards lower positions,
    /// and the line's own word.
    #[inline(always)]
    fn stops_down(&self, l: usize, w: usize) -> (u64, u64) {
        let wpl = self.wpl;
        let c = l * wpl + w;
        let (a, b, own) = (self.words[c - wpl], self.words[c + wpl], self.words[c]);
        let (ca, cb) = if w + 1 < wpl {
            (self.words[c - wpl + 1] << 63, self.words[c + wpl + 1] << 63)
        } else {
            (0, 0)
        };
        (own | (((a >> 1) | ca) & !a) | (((b >> 1) | cb) & !b), own)
    }

    /// First word at or after `w0` of line `l` that may hold a stop for an
    /// upward scan, from the summaries: a word of the line with a blocked
    /// cell, or a word of a side line where a blocked run ends (inside it:
    /// neither all free nor all blocked; at its start: all free after a word
    /// with a blocked cell). Word `goal_w` always may. `None`: nothing stops
    /// the scan before the border.
    #[inline(never)]
    fn next_word_up(&self, l: usize, w0: usize, goal_w: usize, work: &mut usize) -> Option<usize> {
        let spl = self.spl;
        let (a, c, b) = ((l - 1) * spl, l * spl, (l + 1) * spl);
        let side = |base: usize, sw: usize| {
            let any = self.any[base + sw];
            let before = if sw > 0 {
                (any << 1) | (self.any[base + sw - 1] >> 63)
            } else {
                any << 1
            };
            (any & !self.full[base + sw]) | (!any & before)
        };
        let mut sw = w0 >> 6;
        let mut mask = !0u64 << (w0 & 63);
        while sw < spl {
            *work += 1;
            let mut m = self.any[c + sw] | side(a, sw) | side(b, sw);
            if goal_w >> 6 == sw {
                m |= 1 << (goal_w & 63);
            }
            m &= mask;
            if m != 0 {
                let w = (sw << 6) | m.trailing_zeros() as usize;
                return (w < self.wpl).then_some(w);
            }
            sw += 1;
            mask = !0;
        }
        None
    }

    /// Last word at or before `w0` of line `l` that may hold a stop for a
    /// downward scan (the mirror image of [`BitLines::next_word_up`]).
    #[inline(never)]
    fn prev_word_down(
        &self,
        l: usize,
        w0: usize,
        goal_w: usize,
        work: &mut usize,
    ) -> Option<usize> {
        let spl = self.spl;
        let (a, c, b) = ((l - 1) * spl, l * spl, (l + 1) * spl);
        let side = |base: usize, sw: usize| {
            let any = self.any[base + sw];
            let after = if sw + 1 < spl {
                (any >> 1) | (self.any[base + sw + 1] << 63)
            } else {
                any >> 1
            };
            (any & !self.full[base + sw]) | (!any & after)
        };
        let mut sw = w0 >> 6;
        let mut mask = !0u64 >> (63 - (w0 & 63));
        loop {
            *work += 1;
            let mut m = self.any[c + sw] | side(a, sw) | side(b, sw);
            if goal_w >> 6 == sw {
                m |= 1 << (goal_w & 63);
            }
            m &= mask;
            if m != 0 {
                return Some((sw << 6) | (63 - m.leading_zeros() as usize));
            }
            if sw == 0 {
                return None;
            }
            sw -= 1;
            mask = !0;
        }
    }

    /// Scans line `l` upwards from position `from` (included): the first
    /// stop if it is a free cell (a jump point or the goal), `None` if it
    /// is blocked (a dead end). `goal` is the goal's position on this line
    /// (`usize::MAX` when it is not on it).
    #[inline(always)]
    fn scan_up(&self, l: usize, from: usize, goal: usize, work: &mut usize) -> Option<usize> {
        let goal_w = goal >> 6;
        let goal_bit = |w: usize| if w == goal_w { 1u64 << (goal & 63) } else { 0 };
        let mut w = from >> 6;
        *work += 1;
        let (stop, mut own) = self.stops_up(l, w);
        let mut stop = (stop | goal_bit(w)) & (!0u64 << (from & 63));
        while stop == 0 {
            w = self.next_word_up(l, w + 1, goal_w, work)?;
            *work += 1;
            let (st, o) = self.stops_up(l, w);
            (stop, own) = (st | goal_bit(w), o);
        }
        let bit = stop.trailing_zeros();
        (own >> bit & 1 == 0).then_some((w << 6) | bit as usize)
    }

    /// Scans line `l` downwards from position `from` (included); as
    /// [`BitLines::scan_up`].
    #[inline(always)]
    fn scan_down(&self, l: usize, from: usize, goal: usize, work: &mut usize) -> Option<usize> {
        let goal_w = goal >> 6;
        let goal_bit = |w: usize| if w == goal_w { 1u64 << (goal & 63) } else { 0 };
        let mut w = from >> 6;
        *work += 1;
        let (stop, mut own) = self.stops_down(l, w);
        let mut stop = (stop | goal_bit(w)) & (!0u64 >> (63 - (from & 63)));
        while stop == 0 {
            w = self.prev_word_down(l, w - 1, goal_w, work)?;
            *work += 1;
            let (st, o) = self.stops_down(l, w);
            (stop, own) = (st | goal_bit(w), o);
        }
        let bit = 63 - stop.leading_zeros();
        (own >> bit & 1 == 0).then_some((w << 6) | bit as usize)
    }
}

/// What one search reads: the grid's bit rows and columns (never its byte
/// map: the bits hold the same cells in an eighth of the memory, which is
/// what a cold search pays for) and the goal.
struct Scanner<'a> {
    rows: &'a BitLines,
    cols: &'a BitLines,
    /// Padded goal coordinates.
    gx: usize,
    gy: usize,
}

impl Scanner<'_> {
    #[inline(always)]
    fn blocked(&self, x: usize, y: usize) -> bool {
        self.rows.blocked(y, x)
    }

    /// Successor directions (bit `k` = move [`OFFSETS`]`[k]`) of the jump
    /// point at padded `(x, y)` reached by move `k`: the natural ones, and
    /// for a straight move each side where a wall beside the line ends here.
    #[inline(always)]
    fn successors(&self, x: usize, y: usize, k: usize) -> u8 {
        let b = |x: usize, y: usize| self.blocked(x, y);
        // Bits of OFFSETS: 0 E, 1 W, 2 N (+y), 3 S, 4 NE, 5 NW, 6 SE, 7 SW.
        match k {
            0 => {
                let mut m = 1 << 0;
                if b(x - 1, y + 1) && !b(x, y + 1) {
                    m |= (1 << 2) | (1 << 4);
                }
                if b(x - 1, y - 1) && !b(x, y - 1) {
                    m |= (1 << 3) | (1 << 6);
                }
                m
            }
            1 => {
                let mut m = 1 << 1;
                if b(x + 1, y + 1) && !b(x, y + 1) {
                    m |= (1 << 2) | (1 << 5);
                }
                if b(x + 1, y - 1) && !b(x, y - 1) {
                    m |= (1 << 3) | (1 << 7);
                }
                m
            }
            2 => {
                let mut m = 1 << 2;
                if b(x + 1, y - 1) && !b(x + 1, y) {
                    m |= (1 << 0) | (1 << 4);
                }
                if b(x - 1, y - 1) && !b(x - 1, y) {
                    m |= (1 << 1) | (1 << 5);
                }
                m
            }
            3 => {
                let mut m = 1 << 3;
                if b(x + 1, y + 1) && !b(x + 1, y) {
                    m |= (1 << 0) | (1 << 6);
                }
                if b(x - 1, y + 1) && !b(x - 1, y) {
                    m |= (1 << 1) | (1 << 7);
                }
                m
            }
            4 => (1 << 0) | (1 << 2) | (1 << 4),
            5 => (1 << 1) | (1 << 2) | (1 << 5),
            6 => (1 << 0) | (1 << 3) | (1 << 6),
            _ => (1 << 1) | (1 << 3) | (1 << 7),
        }
    }

    /// Straight scan `k` (0 E, 1 W, 2 N, 3 S) from padded `(x, y)`: the
    /// jump point or goal it meets, `None` at a dead end.
    #[inline(always)]
    fn straight(&self, k: usize, x: usize, y: usize, work: &mut usize) -> Option<(usize, usize)> {
        let (gx, gy) = (self.gx, self.gy);
        let on_row = if y == gy { gx } else { usize::MAX };
        let on_col = if x == gx { gy } else { usize::MAX };
        match k {
            0 => self.rows.scan_up(y, x + 1, on_row, work).map(|p| (p, y)),
            1 => self.rows.scan_down(y, x - 1, on_row, work).map(|p| (p, y)),
            2 => self.cols.scan_up(x, y + 1, on_col, work).map(|p| (x, p)),
            _ => self.cols.scan_down(x, y - 1, on_col, work).map(|p| (x, p)),
        }
    }

    /// Diagonal scan `k` (4 NE, 5 NW, 6 SE, 7 SW) from padded `(x, y)`: the
    /// first cell whose straight component scans find something, or the
    /// goal; `None` when the next move is illegal, or when `work` reaches
    /// `budget` (the caller checks which).
    #[inline(always)]
    fn diagonal(
        &self,
        k: usize,
        mut x: usize,
        mut y: usize,
        work: &mut usize,
        budget: usize,
    ) -> Option<(usize, usize)> {
        let (dx, dy) = OFFSETS[k];
        let (h, v) = (usize::from(dx < 0), 2 + usize::from(dy < 0));
        loop {
            let nx = (x as i64 + dx) as usize;
            let ny = (y as i64 + dy) as usize;
            if self.blocked(nx, y) || self.blocked(x, ny) || self.blocked(nx, ny) {
                return None;
            }
            (x, y) = (nx, ny);
            if (x, y) == (self.gx, self.gy)
                || self.straight(h, x, y, work).is_some()
                || self.straight(v, x, y, work).is_some()
            {
                return Some((x, y));
            }
            if *work >= budget {
                return None;
            }
        }
    }
}

impl SearchWorkspace {
    /// Finds an optimal path from `start` to `goal` by jump-point search —
    /// the product's planner; [`SearchWorkspace::search_astar`] is plain A*
    /// with the same results' cost. `budget` bounds the work in the units of
    /// the module docs (expanded jump points plus words scanned), and
    /// [`GridPath::expanded`] reports the units spent. Errors are those of
    /// plain A*, checked in the same order.
    pub fn search(
        &mut self,
        grid: &Grid,
        start: Cell,
        goal: Cell,
        budget: usize,
    ) -> Result<GridPath, PlanError> {
        check_endpoints(grid, start, goal, budget)?;
        let (open, closed) = self.begin(grid, RESERVED_TILES);
        let pw = grid.padded_width();
        let (gx, gy) = (goal.x as usize + 1, goal.y as usize + 1);
        let (sx, sy) = (start.x as usize + 1, start.y as usize + 1);
        let (s, t) = (sy * pw + sx, gy * pw + gx);
        let scan = Scanner {
            rows: grid.row_bits(),
            cols: grid.col_bits(),
            gx,
            gy,
        };
        let heuristic = |x: usize, y: usize| -> u64 {
            let dx = x.abs_diff(gx) as u64;
            let dy = y.abs_diff(gy) as u64;
            let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
            lo * DIAGONAL + (hi - lo) * STRAIGHT
        };

        let tiles = &mut self.tiles;
        let heap = &mut self.heap;
        let sn = tiles.node(sx, sy);
        tiles.pool[sn] = [0, u64::from(open << 3)];
        // As in plain A*: the best successor of the node just expanded waits
        // here and skips the heap when it is still the best open node. An
        // entry's `cell` is the padded index of the jump point it was
        // reached from (its parent), written into the node when it closes.
        let mut pending = Some(Entry {
            priority: priority(heuristic(sx, sy), 0),
            cell: s as u32,
            node: sn as u32,
        });
        let mut work = 0usize;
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
            if work >= budget {
                return Err(PlanError::BudgetExhausted { expanded: work });
            }
            let Entry {
                cell: parent, node, ..
            } = next;
            let here = &mut tiles.pool[node as usize];
            let k = (here[1] & 7) as usize;
            // Closed: the heap slot's bits now hold the parent.
            here[1] = u64::from((closed << 3) | k as u32) | (u64::from(parent) << 32);
            let ge = here[0];
            work += 1;
            let (px, py) = tiles.coords(node as usize);
            let i = py * pw + px;
            if i == t {
                return Ok(reconstruct(pw, tiles, s, t, work));
            }
            let mut dirs = if i == s {
                0xFF
            } else {
                scan.successors(px, py, k)
            };
            while dirs != 0 {
                let d = dirs.trailing_zeros() as usize;
                dirs &= dirs - 1;
                let (found, step) = if d < 4 {
                    (scan.straight(d, px, py, &mut work), STRAIGHT)
                } else {
                    (scan.diagonal(d, px, py, &mut work, budget), DIAGONAL)
                };
                if work >= budget {
                    return Err(PlanError::BudgetExhausted { expanded: work });
                }
                let Some((jx, jy)) = found else { continue };
                let steps = jx.abs_diff(px).max(jy.abs_diff(py)) as u64;
                let ng = ge + steps * step;
                let nj = tiles.node(jx, jy);
                let n = &mut tiles.pool[nj];
                let sj = stamp_of(n);
                if sj == closed || (sj == open && n[0] <= ng) {
                    continue;
                }
                n[0] = ng;
                n[1] = (n[1] & !0xFFFF_FFFF) | u64::from((open << 3) | d as u32);
                let e = Entry {
                    priority: priority(ng + heuristic(jx, jy), ng),
                    cell: i as u32,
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
        }
        Err(PlanError::NoPath { expanded: work })
    }
}

/// Follows the parents from the goal back to the start, filling in every
/// cell of each straight or diagonal run between jump points, and counts
/// the moves for an exact `f64` cost (as plain A* does).
fn reconstruct(pw: usize, tiles: &Tiles, s: usize, t: usize, work: usize) -> GridPath {
    let (mut x, mut y) = (t % pw, t / pw);
    let mut cells = vec![Cell::new(x as u32 - 1, y as u32 - 1)];
    let (mut straight, mut diagonal) = (0u64, 0u64);
    let mut i = t;
    while i != s {
        let parent = (tiles.pool[tiles.reached(x, y)][1] >> 32) as usize;
        let (qx, qy) = (parent % pw, parent / pw);
        let n = x.abs_diff(qx).max(y.abs_diff(qy));
        if qx != x && qy != y {
            diagonal += n as u64;
        } else {
            straight += n as u64;
        }
        for _ in 0..n {
            x = if qx > x {
                x + 1
            } else if qx < x {
                x - 1
            } else {
                x
            };
            y = if qy > y {
                y + 1
            } else if qy < y {
                y - 1
            } else {
                y
            };
            cells.push(Cell::new(x as u32 - 1, y as u32 - 1));
        }
        i = parent;
    }
    cells.reverse();
    GridPath {
        cells,
        cost: straight as f64 + diagonal as f64 * std::f64::consts::SQRT_2,
        expanded: work,
    }
}

/// One-off jump-point search with a fresh workspace. Prefer
/// [`SearchWorkspace::search`] when planning repeatedly.
pub fn jps(grid: &Grid, start: Cell, goal: Cell, budget: usize) -> Result<GridPath, PlanError> {
    SearchWorkspace::new().search(grid, start, goal, budget)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::astar::{astar, path_cost};
    use crate::planner::movingai;

    /// xorshift64: reproducible grids without a dependency.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }

        fn below(&mut self, n: u32) -> u32 {
            (self.next() % u64::from(n)) as u32
        }
    }

    fn random_grid(w: u32, h: u32, density: f64, rng: &mut Rng) -> Grid {
        let mut g = Grid::new(w, h);
        let cut = (density * u64::MAX as f64) as u64;
        for y in 0..h {
            for x in 0..w {
                if rng.next() < cut {
                    g.set_blocked(Cell::new(x, y), true);
                }
            }
        }
        g
    }

    /// The wall of the benchmark: a column down the middle with a one-cell
    /// gap next to the far end.
    fn walled(n: u32) -> Grid {
        let mut g = Grid::new(n, n);
        for y in 0..n {
            if y + 2 != n {
                g.set_blocked(Cell::new(n / 2, y), true);
            }
        }
        g
    }

    /// `p` is a legal path from `s` to `t` (every step one 8-connected move
    /// between free cells, no corner cut) of cost `p.cost`.
    fn check_path(g: &Grid, s: Cell, t: Cell, p: &GridPath, what: &str) {
        assert_eq!(p.cells.first(), Some(&s), "{what}: starts at the start");
        assert_eq!(p.cells.last(), Some(&t), "{what}: ends at the goal");
        let legal = path_cost(g, &p.cells).unwrap_or_else(|| panic!("{what}: illegal path"));
        assert!(
            (legal - p.cost).abs() < 1e-9,
            "{what}: {legal} vs {}",
            p.cost
        );
    }

    /// JPS (with `ws`, reused) against plain A* (fresh) on one query: same
    /// result kind, same optimal cost, a legal path.
    fn agree(ws: &mut SearchWorkspace, g: &Grid, s: Cell, t: Cell, what: &str) {
        let want = astar(g, s, t, usize::MAX);
        let got = ws.search(g, s, t, usize::MAX);
        match (&got, &want) {
            (Ok(p), Ok(q)) => {
                assert!(
                    (p.cost - q.cost).abs() < 1e-9,
                    "{what}: jps {} vs A* {}",
                    p.cost,
                    q.cost
                );
                check_path(g, s, t, p, what);
            }
            (Err(PlanError::NoPath { .. }), Err(PlanError::NoPath { .. })) => {}
            (Err(a), Err(b)) if a == b => {}
            _ => panic!("{what}: jps {got:?}, A* {want:?}"),
        }
    }

    #[test]
    fn bench_shapes_match_plain_astar() {
        let mut ws = SearchWorkspace::new();
        for n in [3u32, 10, 62, 63, 64, 65, 100, 130] {
            let corner = Cell::new(n - 1, n - 1);
            agree(&mut ws, &Grid::new(n, n), Cell::new(0, 0), corner, "open");
            let w = walled(n);
            agree(&mut ws, &w, Cell::new(0, 0), Cell::new(n - 1, 0), "wall");
            let mut seed = 0x9E37_79B9_7F4A_7C15u64;
            // As bench_planner: 20 % random, corners freed, the next seed
            // when they are not connected.
            loop {
                let mut g = random_grid(n, n, 0.2, &mut Rng(seed));
                g.set_blocked(Cell::new(0, 0), false);
                g.set_blocked(corner, false);
                if astar(&g, Cell::new(0, 0), corner, usize::MAX).is_ok() {
                    agree(&mut ws, &g, Cell::new(0, 0), corner, "random20");
                    break;
                }
                seed += 1;
            }
        }
    }

    #[test]
    fn seeded_random_grids_match_plain_astar() {
        let sizes = [
            (1, 1),
            (1, 50),
            (50, 1),
            (2, 2),
            (3, 7),
            (16, 16),
            (31, 17),
            (62, 40),
            (63, 63),
            (64, 9),
            (65, 66),
            (127, 30),
            (128, 128),
        ];
        let densities = [0.0, 0.02, 0.1, 0.2, 0.3, 0.4, 0.5];
        let mut ws = SearchWorkspace::new();
        let mut queries = 0;
        for seed in 1..=30u64 {
            for &(w, h) in &sizes {
                for &d in &densities {
                    let mut rng = Rng(seed.wrapping_mul(0x2545_F491_4F6C_DD1D) | 1);
                    let g = random_grid(w, h, d, &mut rng);
                    for q in 0..4 {
                        let s = Cell::new(rng.below(w), rng.below(h));
                        let t = Cell::new(rng.below(w), rng.below(h));
                        let what =
                            format!("seed {seed} {w}x{h} density {d} query {q}: {s:?} -> {t:?}");
                        agree(&mut ws, &g, s, t, &what);
                        queries += 1;
                    }
                }
            }
        }
        assert_eq!(queries, 30 * 13 * 7 * 4);
    }

    /// Rooms (walls every few cells with random doors) and larger random
    /// grids: long scans broken by many wall ends, and lines of more than
    /// one bit word with obstacles in both.
    #[test]
    fn rooms_and_larger_random_grids_match_plain_astar() {
        let mut ws = SearchWorkspace::new();
        for seed in 1..=10u64 {
            let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let (w, h) = (60 + rng.below(200), 60 + rng.below(200));
            let room = 4 + rng.below(12);
            let mut g = random_grid(w, h, 0.02 * (seed % 4) as f64, &mut rng);
            for y in 0..h {
                for x in 0..w {
                    if (x % room == 0 || y % room == 0) && rng.below(5) != 0 {
                        g.set_blocked(Cell::new(x, y), true);
                    }
                }
            }
            for q in 0..8 {
                let s = Cell::new(rng.below(w), rng.below(h));
                let t = Cell::new(rng.below(w), rng.below(h));
                let what =
                    format!("rooms seed {seed} {w}x{h} room {room} query {q}: {s:?} -> {t:?}");
                agree(&mut ws, &g, s, t, &what);
            }
            let d = [0.05, 0.15, 0.25, 0.35][seed as usize % 4];
            let g = random_grid(300, 280, d, &mut rng);
            for q in 0..4 {
                let s = Cell::new(rng.below(300), rng.below(280));
                let t = Cell::new(rng.below(300), rng.below(280));
                let what =
                    format!("random seed {seed} 300x280 density {d} query {q}: {s:?} -> {t:?}");
                agree(&mut ws, &g, s, t, &what);
            }
        }
    }

    /// Lines longer than 4096 cells: scans that cross summary words, in
    /// both directions and both orientations.
    #[test]
    fn long_lines_match_plain_astar() {
        let mut ws = SearchWorkspace::new();
        for seed in 1..=6u64 {
            let mut rng = Rng(seed * 0x9E37_79B9 + 7);
            for (w, h) in [(5000u32, 3u32), (3, 5000), (4300, 5), (5, 4300)] {
                let g = random_grid(w, h, 0.0005 * seed as f64, &mut rng);
                for q in 0..3 {
                    let s = Cell::new(rng.below(w), rng.below(h));
                    let t = Cell::new(rng.below(w), rng.below(h));
                    let what = format!("seed {seed} {w}x{h} query {q}: {s:?} -> {t:?}");
                    agree(&mut ws, &g, s, t, &what);
                }
                // End to end along the long side, both ways.
                let (a, b) = (Cell::new(0, 0), Cell::new(w - 1, h - 1));
                if !g.is_blocked(a) && !g.is_blocked(b) {
                    agree(&mut ws, &g, a, b, &format!("seed {seed} {w}x{h} corners"));
                    agree(&mut ws, &g, b, a, &format!("seed {seed} {w}x{h} back"));
                }
            }
        }
    }

    #[test]
    fn moving_ai_arena_scenarios_are_optimal() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/movingai");
        let grid = movingai::load_map(format!("{dir}/yard.map")).expect("yard.map");
        let scens = movingai::load_scenarios(format!("{dir}/yard.map.scen")).expect("scen");
        assert!(!scens.is_empty());
        let mut ws = SearchWorkspace::new();
        for (i, sc) in scens.iter().enumerate() {
            let p = ws
                .search(&grid, sc.start, sc.goal, usize::MAX)
                .unwrap_or_else(|e| panic!("scenario {i}: {e}"));
            assert!(
                (p.cost - sc.optimal_length).abs() < 1e-4,
                "scenario {i}: {} vs {}",
                p.cost,
                sc.optimal_length
            );
            check_path(&grid, sc.start, sc.goal, &p, &format!("scenario {i}"));
            // And the reverse direction agrees with plain A*.
            agree(
                &mut ws,
                &grid,
                sc.goal,
                sc.start,
                &format!("scenario {i} reversed"),
            );
        }
    }

    #[test]
    fn trivial_unreachable_and_invalid_queries_match_plain_astar() {
        let mut g = walled(10);
        // Close the gap: the two halves are disconnected.
        g.set_blocked(Cell::new(5, 8), true);
        let same = jps(&g, Cell::new(3, 3), Cell::new(3, 3), 1).expect("start is the goal");
        assert_eq!(same.cells, vec![Cell::new(3, 3)]);
        assert_eq!(same.cost, 0.0);
        assert!(matches!(
            jps(&g, Cell::new(0, 0), Cell::new(9, 9), usize::MAX),
            Err(PlanError::NoPath { .. })
        ));
        for (s, t) in [
            (Cell::new(5, 3), Cell::new(0, 0)),
            (Cell::new(0, 0), Cell::new(5, 3)),
            (Cell::new(10, 0), Cell::new(0, 0)),
            (Cell::new(0, 0), Cell::new(0, 10)),
            (Cell::new(10, 10), Cell::new(5, 3)),
            (Cell::new(5, 3), Cell::new(5, 4)),
        ] {
            assert_eq!(jps(&g, s, t, 100), astar(&g, s, t, 100), "{s:?} -> {t:?}");
        }
        assert_eq!(
            jps(&g, Cell::new(5, 3), Cell::new(0, 0), 100),
            Err(PlanError::StartBlocked(Cell::new(5, 3)))
        );
        assert_eq!(
            jps(&g, Cell::new(0, 0), Cell::new(0, 0), 0),
            Err(PlanError::BudgetExhausted { expanded: 0 })
        );
        // Corner cutting is never a way through.
        let mut g = Grid::new(2, 2);
        g.set_blocked(Cell::new(1, 0), true);
        g.set_blocked(Cell::new(0, 1), true);
        assert!(matches!(
            jps(&g, Cell::new(0, 0), Cell::new(1, 1), usize::MAX),
            Err(PlanError::NoPath { .. })
        ));
    }

    #[test]
    fn budget_bounds_the_work_and_huge_searches_run_out() {
        let g = walled(200);
        let (s, t) = (Cell::new(0, 0), Cell::new(199, 0));
        let full = jps(&g, s, t, usize::MAX).expect("path");
        let short = jps(&g, s, t, full.expanded - 1);
        assert!(
            matches!(short, Err(PlanError::BudgetExhausted { expanded }) if expanded >= full.expanded - 1),
            "{short:?}"
        );
        let exact = jps(&g, s, t, full.expanded).expect("the units it needed are enough");
        assert_eq!(exact, full);
        // A few units stop a search well inside its first diagonal scan.
        let r = jps(&Grid::new(3000, 3000), s, Cell::new(2999, 2998), 10);
        assert!(
            matches!(r, Err(PlanError::BudgetExhausted { expanded }) if expanded < 20),
            "{r:?}"
        );
        // A search that floods a large random grid spends the controller's
        // budget (route.rs / astar_search_map: 250 000) and stops.
        let mut rng = Rng(99);
        let mut g = random_grid(1500, 1500, 0.3, &mut rng);
        for y in 0..1500 {
            g.set_blocked(Cell::new(1498, y), true);
        }
        g.set_blocked(s, false);
        g.set_blocked(Cell::new(1499, 0), false);
        let r = jps(&g, s, Cell::new(1499, 0), 250_000);
        assert!(matches!(r, Err(PlanError::BudgetExhausted { .. })), "{r:?}");
    }

    #[test]
    fn one_workspace_serves_jps_and_plain_astar_alternately() {
        let mut rng = Rng(5);
        let g = random_grid(90, 70, 0.25, &mut rng);
        let big = Grid::new(300, 20);
        let mut ws = SearchWorkspace::new();
        let mut fresh = SearchWorkspace::new();
        for q in 0..40 {
            let s = Cell::new(rng.below(90), rng.below(70));
            let t = Cell::new(rng.below(90), rng.below(70));
            let a = ws.search(&g, s, t, usize::MAX);
            let b = ws.search_astar(&g, s, t, usize::MAX);
            assert_eq!(a, jps(&g, s, t, usize::MAX), "query {q}: reuse changed jps");
            assert_eq!(b, fresh.search_astar(&g, s, t, usize::MAX), "query {q}");
            if q % 10 == 0 {
                // Another grid size resets the layout in between.
                let c = ws.search(&big, Cell::new(0, 0), Cell::new(299, 19), usize::MAX);
                assert!(c.is_ok());
            }
        }
    }
}
