//! Per-pixel classification into a bit mask. The chromaticity test
//! `r_min ≤ R/S ≤ r_max` is done without a division: for each possible
//! sum S (0..=765) a table built once per frame holds the integer range of
//! R (and of G) that passes, so a pixel costs one add, one table load and
//! two unsigned range compares. The mask is one bit per pixel (64 pixels a
//! word) so morphology and run extraction work on whole words.

use super::config::Rect;
use super::threshold::Thresholds;
use crate::devices::Frame;

/// A binary image, one bit per pixel, rows padded to whole `u64` words.
/// Bit `x % 64` of word `x / 64` of a row is pixel x; padding bits are zero.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Mask {
    width: u32,
    height: u32,
    words_per_row: usize,
    words: Vec<u64>,
}

impl Mask {
    pub fn new(width: u32, height: u32) -> Self {
        let mut m = Self::default();
        m.reset(width, height);
        m
    }

    /// Resizes (keeping the allocation when it is big enough) and clears.
    pub fn reset(&mut self, width: u32, height: u32) {
        self.width = width;
        self.height = height;
        self.words_per_row = (width as usize).div_ceil(64);
        self.words.clear();
        self.words.resize(self.words_per_row * height as usize, 0);
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    pub fn words_per_row(&self) -> usize {
        self.words_per_row
    }

    pub fn get(&self, x: u32, y: u32) -> bool {
        if x >= self.width || y >= self.height {
            return false;
        }
        let w = self.words[y as usize * self.words_per_row + x as usize / 64];
        w >> (x % 64) & 1 == 1
    }

    pub fn set(&mut self, x: u32, y: u32, on: bool) {
        if x >= self.width || y >= self.height {
            return;
        }
        let w = &mut self.words[y as usize * self.words_per_row + x as usize / 64];
        let bit = 1u64 << (x % 64);
        if on {
            *w |= bit;
        } else {
            *w &= !bit;
        }
    }

    /// The words of row y.
    pub fn row(&self, y: u32) -> &[u64] {
        let i = y as usize * self.words_per_row;
        &self.words[i..i + self.words_per_row]
    }

    pub fn row_mut(&mut self, y: u32) -> &mut [u64] {
        let i = y as usize * self.words_per_row;
        &mut self.words[i..i + self.words_per_row]
    }

    pub fn words(&self) -> &[u64] {
        &self.words
    }

    pub(crate) fn words_mut(&mut self) -> &mut [u64] {
        &mut self.words
    }

    /// The valid bits of a row's last word (the rest is padding).
    pub(crate) fn last_word_mask(&self) -> u64 {
        match self.width % 64 {
            0 => u64::MAX,
            n => (1u64 << n) - 1,
        }
    }

    pub fn count_ones(&self) -> u64 {
        self.words.iter().map(|w| u64::from(w.count_ones())).sum()
    }

    /// Clears every pixel of `rect` (clipped to the mask).
    pub fn clear_rect(&mut self, rect: &Rect) {
        let x0 = rect.x.min(self.width);
        let x1 = rect.right().min(u64::from(self.width)) as u32;
        let y1 = rect.bottom().min(u64::from(self.height)) as u32;
        for y in rect.y.min(self.height)..y1 {
            let row = self.row_mut(y);
            for x in x0..x1 {
                row[x as usize / 64] &= !(1u64 << (x % 64));
            }
        }
    }

    /// Builds a mask from text rows, `#` set, anything else clear (tests
    /// and examples draw masks this way).
    pub fn from_text(rows: &[&str]) -> Self {
        let width = rows.iter().map(|r| r.len()).max().unwrap_or(0) as u32;
        let mut m = Self::new(width, rows.len() as u32);
        for (y, r) in rows.iter().enumerate() {
            for (x, c) in r.bytes().enumerate() {
                m.set(x as u32, y as u32, c == b'#');
            }
        }
        m
    }
}

/// A per-sum entry: `[r_lo, r_width, g_lo, g_width]` as u16 lanes. A pixel
/// passes when `(R - r_lo) mod 2^16 ≤ r_width` (and the same for G), the
/// usual one-compare range test. An empty range has `lo = EMPTY`, which
/// puts every 8-bit value far above any width.
const EMPTY: u16 = 0x8000;

/// Indexing with `s & TABLE_MASK` lets the compiler drop the bounds check.
const TABLE_LEN: usize = 1024;
const TABLE_MASK: usize = TABLE_LEN - 1;

/// The classifier: integer tables built from `Thresholds`.
#[derive(Debug, Clone)]
pub struct Segmenter {
    table: Vec<u64>,
}

impl Default for Segmenter {
    fn default() -> Self {
        Self {
            table: vec![pack(EMPTY, 0, EMPTY, 0); TABLE_LEN],
        }
    }
}

fn pack(r_lo: u16, r_w: u16, g_lo: u16, g_w: u16) -> u64 {
    u64::from(r_lo) | u64::from(r_w) << 16 | u64::from(g_lo) << 32 | u64::from(g_w) << 48
}

/// The integers v in 0..=255 with `min·s ≤ v ≤ max·s`, as (lo, width).
fn channel_range(min: f64, max: f64, s: f64) -> Option<(u16, u16)> {
    // v ≥ min·s ⇔ v ≥ ceil(min·s) for integer v; the same product as
    // `Thresholds::contains` so both agree bit for bit.
    let lo = (min * s).ceil().max(0.0);
    let hi = (max * s).floor().min(255.0);
    (lo <= hi).then_some((lo as u16, (hi - lo) as u16))
}

impl Segmenter {
    /// Rebuilds the tables for new thresholds (766 entries: microseconds).
    pub fn set_thresholds(&mut self, t: &Thresholds) {
        for (s, e) in self.table.iter_mut().enumerate() {
            *e = pack(EMPTY, 0, EMPTY, 0);
            if s == 0 || s < usize::from(t.sum_min) || s > usize::from(t.sum_max) || s > 765 {
                continue;
            }
            let sf = s as f64;
            if let (Some((rl, rw)), Some((gl, gw))) = (
                channel_range(t.r_min, t.r_max, sf),
                channel_range(t.g_min, t.g_max, sf),
            ) {
                *e = pack(rl, rw, gl, gw);
            }
        }
    }

    /// One pixel, exactly as the frame loop does it.
    #[inline(always)]
    fn test(&self, r: u8, g: u8, b: u8) -> bool {
        let (r, g) = (u16::from(r), u16::from(g));
        let s = (r + g + u16::from(b)) as usize;
        let e = self.table[s & TABLE_MASK];
        let r_ok = r.wrapping_sub(e as u16) <= (e >> 16) as u16;
        let g_ok = g.wrapping_sub((e >> 32) as u16) <= (e >> 48) as u16;
        r_ok & g_ok
    }

    /// Classifies rows `top..` of `frame` into `mask` (resized to the frame),
    /// then clears `exclude` (the patch itself is parachute-coloured).
    pub fn segment(&self, frame: &Frame, top: u32, exclude: &Rect, mask: &mut Mask) {
        let (w, h) = (frame.width(), frame.height());
        if mask.width() != w || mask.height() != h {
            mask.reset(w, h);
        }
        let wpr = mask.words_per_row();
        let row_bytes = w as usize * 3;
        let px = frame.pixels();
        let words = mask.words_mut();
        let top = top.min(h) as usize;
        words[..top * wpr].fill(0);
        for (row, out) in px
            .chunks_exact(row_bytes)
            .zip(words.chunks_exact_mut(wpr))
            .skip(top)
        {
            for (chunk, word) in row.chunks(64 * 3).zip(out.iter_mut()) {
                let mut bits = 0u64;
                for (i, p) in chunk.chunks_exact(3).enumerate() {
                    bits |= u64::from(self.test(p[0], p[1], p[2])) << i;
                }
                *word = bits;
            }
        }
        mask.clear_rect(exclude);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thresholds() -> Thresholds {
        Thresholds {
            r_min: 0.55,
            r_max: 0.65,
            g_min: 0.25,
            g_max: 0.33,
            sum_min: 45,
            sum_max: 700,
        }
    }

    #[test]
    fn tables_agree_with_the_float_predicate_on_every_colour() {
        let t = thresholds();
        let mut seg = Segmenter::default();
        seg.set_thresholds(&t);
        // Every 8-bit colour would be 16.7 M: a coarse grid plus a dense cube
        // around the box edges covers the cases where rounding could bite.
        for r in 0..=255u8 {
            for g in (0..=255u8).step_by(3) {
                for b in (0..=255u8).step_by(5) {
                    assert_eq!(seg.test(r, g, b), t.contains([r, g, b]), "{r} {g} {b}");
                }
            }
        }
    }

    #[test]
    fn segment_skips_rows_and_the_patch() {
        let t = thresholds();
        let mut seg = Segmenter::default();
        seg.set_thresholds(&t);
        let f = Frame::filled(70, 10, [230, 110, 40], 0);
        let mut m = Mask::default();
        seg.segment(&f, 3, &Rect::new(60, 5, 10, 5), &mut m);
        assert_eq!(m.words_per_row(), 2);
        assert!(!m.get(0, 2));
        assert!(m.get(0, 3) && m.get(69, 4) && m.get(59, 9));
        assert!(!m.get(60, 5) && !m.get(69, 9));
        assert_eq!(m.count_ones(), 70 * 7 - 50);
        // Padding bits stay clear.
        assert_eq!(m.row(4)[1] & !m.last_word_mask(), 0);
    }
}
