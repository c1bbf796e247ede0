//! The planner's occupancy grid: `width × height` square cells, each free or
//! blocked (a no-go cell).
//!
//! Cells are addressed `(x, y)` with `x` the column and `y` the row. For maps
//! built from a mission area, row 0 is the south row and column 0 the west
//! column (row-major from the south-west corner); for Moving AI benchmark
//! grids `y` is just the file's row index. Anything outside the grid counts as
//! blocked, so a search can never leave the map.
//!
//! Storage: one byte per cell with a one-cell blocked border around the map.
//! The border lets the search look at all eight neighbours of any in-map cell
//! without a bounds check, which is a large part of what makes it fast. Files
//! use the packed bitset of [`Grid::to_bytes`] instead.
//!
//! The same padded map is also kept as bits, twice: once row by row and once
//! column by column ([`BitLines`]), each with summary bits per 64 cells.
//! Jump-point search (`jps`) scans straight lines for the next blocked cell
//! or the next place a wall beside the line ends; on bits it reads 64 cells
//! per word, and the summaries let it skip 4096 open cells per word. They
//! are kept up to date by every change of a cell, so a search on a grid
//! never pays for building them (about 1/4 more memory than the byte map).

use std::collections::VecDeque;

/// A cell address: `x` = column, `y` = row (row 0 is the south row of a map).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Cell {
    pub x: u32,
    pub y: u32,
}

impl Cell {
    pub const fn new(x: u32, y: u32) -> Self {
        Self { x, y }
    }
}

/// Value of a blocked cell in the padded byte map (free cells are 0).
pub(crate) const BLOCKED: u8 = 1;

/// Errors building a grid from packed bytes.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GridError {
    #[error("grid of {width}×{height} cells needs {expected} bytes of bitset, got {got}")]
    BitsetLength {
        width: u32,
        height: u32,
        expected: usize,
        got: usize,
    },
    #[error("bitset has bits set past the last cell (byte {byte}); width/height probably wrong")]
    PaddingBits { byte: usize },
    #[error("grid of {width}×{height} cells is too large to address")]
    TooLarge { width: u32, height: u32 },
}

/// Lines of bits, one bit per padded cell (1 = blocked), `lines` lines of
/// `len` bits each, with two summary bits per 64-bit word. Line `l`'s bit
/// `i` is bit `i % 64` of word `l × wpl + i / 64`; the bits past `len` in a
/// line's last word are set (as if blocked). Summary bit `j` of line `l`
/// (bit `j % 64` of word `l × spl + j / 64` of a summary) is set in `any`
/// when word `j` of the line holds a blocked cell, and in `full` when every
/// cell of it is blocked — where, for the summaries, an inner line's own
/// border cells (its first and last) and padding count as free, and the two
/// border lines as wholly blocked. So the summaries describe the map's
/// inside, and a scan that finds nothing in them has reached the border.
#[derive(Clone, PartialEq, Eq)]
pub(crate) struct BitLines {
    lines: usize,
    /// Bits per line.
    pub(crate) len: usize,
    /// Words per line.
    pub(crate) wpl: usize,
    /// Summary words per line.
    pub(crate) spl: usize,
    pub(crate) words: Vec<u64>,
    pub(crate) any: Vec<u64>,
    pub(crate) full: Vec<u64>,
}

impl BitLines {
    /// `lines` lines of `len` free cells (only the padding bits past `len` set).
    fn new(lines: usize, len: usize) -> Self {
        let wpl = len.div_ceil(64);
        let spl = wpl.div_ceil(64);
        let mut b = Self {
            lines,
            len,
            wpl,
            spl,
            words: vec![0u64; lines * wpl],
            any: vec![0u64; lines * spl],
            full: vec![0u64; lines * spl],
        };
        if !len.is_multiple_of(64) {
            let pad = !0u64 << (len % 64);
            for l in 0..lines {
                b.words[l * wpl + wpl - 1] = pad;
                b.summarise(l, wpl - 1);
            }
        }
        b
    }

    /// Brings the summary bits of word `j` of `line` up to date.
    #[inline]
    fn summarise(&mut self, line: usize, j: usize) {
        let mut word = self.words[line * self.wpl + j];
        if line == 0 || line + 1 == self.lines {
            word = !0;
        } else {
            if j == 0 {
                word &= !1;
            }
            if j + 1 == self.wpl {
                // Keep only the bits before the last cell.
                word &= (1u64 << ((self.len - 1) % 64)) - 1;
            }
        }
        let (s, bit) = (line * self.spl + j / 64, 1u64 << (j % 64));
        if word != 0 {
            self.any[s] |= bit;
        } else {
            self.any[s] &= !bit;
        }
        if word == !0 {
            self.full[s] |= bit;
        } else {
            self.full[s] &= !bit;
        }
    }

    #[inline]
    fn set(&mut self, line: usize, i: usize, blocked: bool) {
        let w = line * self.wpl + i / 64;
        if blocked {
            self.words[w] |= 1 << (i % 64);
        } else {
            self.words[w] &= !(1 << (i % 64));
        }
        self.summarise(line, i / 64);
    }

    /// Sets every bit of `line` (a border line).
    fn fill(&mut self, line: usize) {
        self.words[line * self.wpl..(line + 1) * self.wpl].fill(!0);
        for j in 0..self.wpl {
            self.summarise(line, j);
        }
    }
}

/// An occupancy grid. See the module docs for the layout.
#[derive(Clone, PartialEq, Eq)]
pub struct Grid {
    width: u32,
    height: u32,
    /// `(width + 2) × (height + 2)` bytes, row-major, border rows/columns blocked.
    cells: Vec<u8>,
    blocked: usize,
    /// The same cells as bits: line `py` holds padded row `py`, bit `px`.
    rows: BitLines,
    /// The same cells as bits: line `px` holds padded column `px`, bit `py`.
    cols: BitLines,
}

impl std::fmt::Debug for Grid {
    // The cell array can be millions of bytes: print only the shape.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Grid")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("blocked", &self.blocked)
            .finish()
    }
}

impl Grid {
    /// An all-free grid. Panics only if `(width + 2) × (height + 2)` does not
    /// fit in memory addressing (u32 indices); use [`Grid::try_new`] for
    /// sizes that come from outside.
    pub fn new(width: u32, height: u32) -> Self {
        match Self::try_new(width, height) {
            Ok(g) => g,
            Err(e) => panic!("{e}"),
        }
    }

    /// An all-free grid, refusing sizes whose padded cell count does not fit
    /// a `u32` index (the search stores indices as `u32`).
    pub fn try_new(width: u32, height: u32) -> Result<Self, GridError> {
        let pw = u64::from(width) + 2;
        let ph = u64::from(height) + 2;
        if pw * ph > u64::from(u32::MAX) {
            return Err(GridError::TooLarge { width, height });
        }
        let (pw, ph) = (pw as usize, ph as usize);
        let mut cells = vec![0u8; pw * ph];
        // Border: first and last padded rows, first and last padded column.
        cells[..pw].fill(BLOCKED);
        cells[(ph - 1) * pw..].fill(BLOCKED);
        for row in 1..ph - 1 {
            cells[row * pw] = BLOCKED;
            cells[row * pw + pw - 1] = BLOCKED;
        }
        let mut rows = BitLines::new(ph, pw);
        let mut cols = BitLines::new(pw, ph);
        rows.fill(0);
        rows.fill(ph - 1);
        for py in 1..ph - 1 {
            rows.set(py, 0, true);
            rows.set(py, pw - 1, true);
        }
        cols.fill(0);
        cols.fill(pw - 1);
        for px in 1..pw - 1 {
            cols.set(px, 0, true);
            cols.set(px, ph - 1, true);
        }
        Ok(Self {
            width,
            height,
            cells,
            blocked: 0,
            rows,
            cols,
        })
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// Number of cells, `width × height`.
    pub fn len(&self) -> usize {
        self.width as usize * self.height as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn in_bounds(&self, c: Cell) -> bool {
        c.x < self.width && c.y < self.height
    }

    /// Signed-coordinate variant used by geometry code that may step off the map.
    pub fn in_bounds_i(&self, x: i64, y: i64) -> bool {
        x >= 0 && y >= 0 && x < i64::from(self.width) && y < i64::from(self.height)
    }

    /// True for blocked cells and for every cell outside the grid.
    pub fn is_blocked(&self, c: Cell) -> bool {
        !self.in_bounds(c) || self.cells[self.padded_index(c)] != 0
    }

    /// [`Grid::is_blocked`] with signed coordinates (off-map is blocked).
    pub fn is_blocked_i(&self, x: i64, y: i64) -> bool {
        if !self.in_bounds_i(x, y) {
            return true;
        }
        self.cells[self.padded_index(Cell::new(x as u32, y as u32))] != 0
    }

    /// Marks a cell blocked or free. Out-of-bounds cells are ignored (they are
    /// always blocked); returns whether the cell was in bounds.
    pub fn set_blocked(&mut self, c: Cell, blocked: bool) -> bool {
        if !self.in_bounds(c) {
            return false;
        }
        let i = self.padded_index(c);
        let was = self.cells[i] != 0;
        if was != blocked {
            self.cells[i] = if blocked { BLOCKED } else { 0 };
            let (px, py) = (c.x as usize + 1, c.y as usize + 1);
            self.rows.set(py, px, blocked);
            self.cols.set(px, py, blocked);
            if blocked {
                self.blocked += 1;
            } else {
                self.blocked -= 1;
            }
        }
        true
    }

    /// Number of blocked cells inside the grid (the border is not counted).
    pub fn blocked_count(&self) -> usize {
        self.blocked
    }

    /// Packs the grid as a bitset: bit `i = y * width + x` is stored in byte
    /// `i / 8` at bit `i % 8`, least significant bit first; 1 = blocked. The
    /// last byte's unused high bits are zero.
    pub fn to_bytes(&self) -> Vec<u8> {
        let n = self.len();
        let mut out = vec![0u8; n.div_ceil(8)];
        let pw = self.padded_width();
        let w = self.width as usize;
        for y in 0..self.height as usize {
            let row = &self.cells[(y + 1) * pw + 1..(y + 1) * pw + 1 + w];
            for (x, &v) in row.iter().enumerate() {
                if v != 0 {
                    let i = y * w + x;
                    out[i / 8] |= 1 << (i % 8);
                }
            }
        }
        out
    }

    /// Inverse of [`Grid::to_bytes`]. The byte count must be exactly
    /// `ceil(width × height / 8)` and the unused bits of the last byte zero:
    /// either being wrong almost always means width/height do not match the data.
    pub fn from_bytes(width: u32, height: u32, bytes: &[u8]) -> Result<Self, GridError> {
        let mut g = Self::try_new(width, height)?;
        let n = g.len();
        let expected = n.div_ceil(8);
        if bytes.len() != expected {
            return Err(GridError::BitsetLength {
                width,
                height,
                expected,
                got: bytes.len(),
            });
        }
        if n % 8 != 0 {
            let last = bytes[expected - 1];
            if last >> (n % 8) != 0 {
                return Err(GridError::PaddingBits { byte: expected - 1 });
            }
        }
        let pw = g.padded_width();
        let w = width as usize;
        let mut blocked = 0;
        for y in 0..height as usize {
            for x in 0..w {
                let i = y * w + x;
                if bytes[i / 8] >> (i % 8) & 1 != 0 {
                    g.cells[(y + 1) * pw + x + 1] = BLOCKED;
                    g.rows.set(y + 1, x + 1, true);
                    g.cols.set(x + 1, y + 1, true);
                    blocked += 1;
                }
            }
        }
        g.blocked = blocked;
        Ok(g)
    }

    /// The free cell nearest to `c` (which may itself be off the map), by
    /// breadth-first search over 8-connected rings: the first ring (Chebyshev
    /// distance) holding a free cell wins, and inside that ring the one with
    /// the smallest Euclidean distance, then smallest `y`, then smallest `x`
    /// — deterministic, and close to what a person would pick. `None` if the
    /// grid has no free cell.
    pub fn nearest_free(&self, c: Cell) -> Option<Cell> {
        if self.len() == self.blocked {
            return None;
        }
        // Start from the closest in-bounds cell so an off-map query still works.
        let cx = i64::from(c.x.min(self.width.saturating_sub(1)));
        let cy = i64::from(c.y.min(self.height.saturating_sub(1)));
        let (qx, qy) = (i64::from(c.x), i64::from(c.y));
        if !self.is_blocked_i(cx, cy) {
            return Some(Cell::new(cx as u32, cy as u32));
        }
        let max_r = i64::from(self.width.max(self.height));
        for r in 1..=max_r {
            let mut best: Option<(i64, i64, i64)> = None; // (d², y, x)
            let mut consider = |x: i64, y: i64| {
                if self.is_blocked_i(x, y) {
                    return;
                }
                let d2 = (x - qx).pow(2) + (y - qy).pow(2);
                let key = (d2, y, x);
                match best {
                    Some(b) if b <= key => {}
                    _ => best = Some(key),
                }
            };
            for x in cx - r..=cx + r {
                consider(x, cy - r);
                consider(x, cy + r);
            }
            for y in cy - r + 1..cy + r {
                consider(cx - r, y);
                consider(cx + r, y);
            }
            if let Some((_, y, x)) = best {
                return Some(Cell::new(x as u32, y as u32));
            }
        }
        None
    }

    /// Cells reachable from `c` through free 8-connected moves without corner
    /// cutting; a plain BFS used by tests and tools to tell "no path" apart
    /// from planner bugs.
    pub fn reachable_count(&self, c: Cell) -> usize {
        if self.is_blocked(c) {
            return 0;
        }
        let pw = self.padded_width() as i64;
        let mut seen = vec![false; self.cells.len()];
        let mut q = VecDeque::new();
        let s = self.padded_index(c);
        seen[s] = true;
        q.push_back(s);
        let mut n = 0;
        while let Some(i) = q.pop_front() {
            n += 1;
            for (dx, dy) in NEIGHBOURS {
                let j = (i as i64 + dx + dy * pw) as usize;
                if seen[j] || self.cells[j] != 0 {
                    continue;
                }
                if dx != 0 && dy != 0 {
                    let a = (i as i64 + dx) as usize;
                    let b = (i as i64 + dy * pw) as usize;
                    if self.cells[a] != 0 || self.cells[b] != 0 {
                        continue;
                    }
                }
                seen[j] = true;
                q.push_back(j);
            }
        }
        n
    }

    // ---- crate-internal access for the search -------------------------------

    pub(crate) fn padded_width(&self) -> usize {
        self.width as usize + 2
    }

    pub(crate) fn padded_cells(&self) -> &[u8] {
        &self.cells
    }

    pub(crate) fn padded_index(&self, c: Cell) -> usize {
        (c.y as usize + 1) * self.padded_width() + c.x as usize + 1
    }

    /// The padded map as bit rows (line = padded row, bit = padded column).
    pub(crate) fn row_bits(&self) -> &BitLines {
        &self.rows
    }

    /// The padded map as bit columns (line = padded column, bit = padded row).
    pub(crate) fn col_bits(&self) -> &BitLines {
        &self.cols
    }
}

/// The 8 neighbour offsets (dx, dy): 4 straight then 4 diagonal.
pub(crate) const NEIGHBOURS: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (-1, 1),
    (1, -1),
    (-1, -1),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_bounds_is_blocked_and_counts_track_changes() {
        let mut g = Grid::new(3, 2);
        assert!(!g.is_blocked(Cell::new(2, 1)));
        assert!(g.is_blocked(Cell::new(3, 0)));
        assert!(g.is_blocked(Cell::new(0, 2)));
        assert!(g.is_blocked_i(-1, 0));
        assert!(g.set_blocked(Cell::new(1, 1), true));
        assert!(g.set_blocked(Cell::new(1, 1), true));
        assert!(!g.set_blocked(Cell::new(9, 9), true));
        assert_eq!(g.blocked_count(), 1);
        g.set_blocked(Cell::new(1, 1), false);
        assert_eq!(g.blocked_count(), 0);
    }

    #[test]
    fn bitset_is_row_major_lsb_first_and_round_trips() {
        let mut g = Grid::new(5, 3);
        g.set_blocked(Cell::new(0, 0), true); // bit 0
        g.set_blocked(Cell::new(3, 1), true); // bit 8 -> byte 1 bit 0
        g.set_blocked(Cell::new(4, 2), true); // bit 14 -> byte 1 bit 6
        let b = g.to_bytes();
        assert_eq!(b, vec![0b0000_0001, 0b0100_0001]);
        let back = Grid::from_bytes(5, 3, &b).expect("round trip");
        assert_eq!(back, g);
        assert_eq!(back.blocked_count(), 3);
    }

    #[test]
    fn bitset_errors_name_the_problem() {
        assert!(matches!(
            Grid::from_bytes(5, 3, &[0]),
            Err(GridError::BitsetLength { expected: 2, .. })
        ));
        assert!(matches!(
            Grid::from_bytes(5, 3, &[0, 0b1000_0000]),
            Err(GridError::PaddingBits { byte: 1 })
        ));
    }

    /// Every view of the grid says the same: the bit rows, the bit columns
    /// and their summaries agree with the byte map after any changes, and a
    /// grid read back from bytes equals the one built cell by cell.
    fn assert_views_agree(g: &Grid) {
        let (pw, ph) = (g.padded_width(), g.cells.len() / g.padded_width());
        for (b, lines, len) in [(&g.rows, ph, pw), (&g.cols, pw, ph)] {
            for l in 0..lines {
                for i in 0..b.wpl * 64 {
                    let bit = b.words[l * b.wpl + i / 64] >> (i % 64) & 1 == 1;
                    let want = if i >= len {
                        true
                    } else if std::ptr::eq(b, &g.rows) {
                        g.cells[l * pw + i] != 0
                    } else {
                        g.cells[i * pw + l] != 0
                    };
                    assert_eq!(bit, want, "line {l} bit {i}");
                }
                for j in 0..b.wpl {
                    let mut w = b.words[l * b.wpl + j];
                    // The summaries see the border as described on BitLines.
                    for i in j * 64..(j + 1) * 64 {
                        let bit = 1u64 << (i % 64);
                        if l == 0 || l + 1 == lines {
                            w |= bit;
                        } else if i == 0 || i + 1 >= len {
                            w &= !bit;
                        }
                    }
                    let s = l * b.spl + j / 64;
                    assert_eq!(b.any[s] >> (j % 64) & 1 == 1, w != 0, "any {l} {j}");
                    assert_eq!(b.full[s] >> (j % 64) & 1 == 1, w == !0, "full {l} {j}");
                }
            }
        }
    }

    #[test]
    fn bit_rows_and_columns_follow_every_change() {
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for (w, h) in [(1, 1), (62, 3), (63, 64), (64, 65), (130, 7), (5000, 2)] {
            let mut g = Grid::new(w, h);
            assert_views_agree(&g);
            for _ in 0..(w * h * 2).min(20_000) {
                let c = Cell::new((rnd() % u64::from(w)) as u32, (rnd() % u64::from(h)) as u32);
                g.set_blocked(c, rnd() % 3 != 0);
            }
            // Whole words of blocked cells (the `full` summary).
            for x in 0..w.min(200) {
                g.set_blocked(Cell::new(x, 0), true);
            }
            assert_views_agree(&g);
            let back = Grid::from_bytes(w, h, &g.to_bytes()).expect("round trip");
            assert_eq!(back, g);
        }
    }

    #[test]
    fn nearest_free_is_deterministic() {
        let mut g = Grid::new(7, 7);
        for y in 2..=4 {
            for x in 2..=4 {
                g.set_blocked(Cell::new(x, y), true);
            }
        }
        // From the centre every ring-2 orthogonal neighbour is at distance 2:
        // smallest y, then smallest x wins.
        assert_eq!(g.nearest_free(Cell::new(3, 3)), Some(Cell::new(3, 1)));
        assert_eq!(g.nearest_free(Cell::new(2, 3)), Some(Cell::new(1, 3)));
        assert_eq!(g.nearest_free(Cell::new(0, 0)), Some(Cell::new(0, 0)));
        assert_eq!(g.nearest_free(Cell::new(100, 3)), Some(Cell::new(6, 3)));
        let mut full = Grid::new(2, 2);
        for c in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            full.set_blocked(Cell::new(c.0, c.1), true);
        }
        assert_eq!(full.nearest_free(Cell::new(0, 0)), None);
    }
}
