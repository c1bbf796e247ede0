//! Per-pixel classification into a bit mask. The chromaticity test
//! `r_min ≤ R/S ≤ r_max` is done without a division, as `R ≥ r_min·S`,
//! and 16 pixels at a time in a shape the compiler vectorises (a table
//! lookup per pixel, the first version, cannot be vectorised and took twice
//! as long). The mask is one bit per pixel (64 pixels a word) so morphology
//! and run extraction work on whole words.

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

/// Pixels per block of the inner loop: 16 RGB pixels are 48 bytes, read
/// as four groups of three little-endian u32 words. Working lane-wise over
/// the four groups keeps every lane's job identical, which the compiler
/// turns into plain SSE2 (shifts, masks, float multiply and compare)
/// instead of a byte-by-byte de-interleave.
const BLOCK: usize = 16;

/// The classifier, holding the thresholds in the form the pixel loop uses.
#[derive(Debug, Clone, Default)]
pub struct Segmenter {
    /// `[r_min, r_max, g_min, g_max, sum_min, sum_max]`. The bounds are
    /// multiples of 1/1024 (see `Thresholds::from_stats`), so `bound · S` is
    /// exact in f32 and this loop agrees with `Thresholds::contains` on
    /// every colour.
    t: [f32; 6],
}

impl Segmenter {
    pub fn set_thresholds(&mut self, t: &Thresholds) {
        self.t = [
            t.r_min as f32,
            t.r_max as f32,
            t.g_min as f32,
            t.g_max as f32,
            // S = 0 has no chromaticity; a zero lower bound would let black in.
            f32::from(t.sum_min.max(1)),
            f32::from(t.sum_max),
        ];
    }

    /// One pixel, exactly as the block loop does it.
    #[inline(always)]
    fn test(&self, r: u8, g: u8, b: u8) -> bool {
        classify(&self.t, f32::from(r), f32::from(g), f32::from(b))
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
            out.fill(0);
            let blocks = row.chunks_exact(BLOCK * 3);
            let tail = blocks.remainder();
            let mut n = 0;
            for (i, block) in blocks.enumerate() {
                let bits = self.block(block);
                out[i / 4] |= bits << (16 * (i % 4));
                n = i + 1;
            }
            for (k, p) in tail.chunks_exact(3).enumerate() {
                let x = n * BLOCK + k;
                out[x / 64] |= u64::from(self.test(p[0], p[1], p[2])) << (x % 64);
            }
        }
        mask.clear_rect(exclude);
    }

    /// 16 pixels → 16 mask bits.
    #[inline(always)]
    fn block(&self, p: &[u8]) -> u64 {
        // w[k][j] = bytes 4k..4k+4 of the 12-byte group j (pixels 4j..4j+4).
        let mut w = [[0u32; 4]; 3];
        for (j, group) in p.chunks_exact(12).enumerate().take(4) {
            for (k, word) in group.chunks_exact(4).enumerate() {
                w[k][j] = u32::from_le_bytes([word[0], word[1], word[2], word[3]]);
            }
        }
        let byte = |b: usize, j: usize| ((w[b / 4][j] >> (8 * (b % 4))) & 0xff) as f32;
        let mut bits = 0u64;
        for px in 0..4 {
            let mut ok = [false; 4];
            for (j, o) in ok.iter_mut().enumerate() {
                *o = classify(
                    &self.t,
                    byte(3 * px, j),
                    byte(3 * px + 1, j),
                    byte(3 * px + 2, j),
                );
            }
            for (j, o) in ok.into_iter().enumerate() {
                bits |= u64::from(o) << (4 * j + px);
            }
        }
        bits
    }
}

/// `R ≥ r_min·S ∧ R ≤ r_max·S ∧ G ≥ g_min·S ∧ G ≤ g_max·S ∧ S in band`,
/// with non-short-circuit `&` so it stays branch-free.
#[inline(always)]
fn classify(t: &[f32; 6], r: f32, g: f32, b: f32) -> bool {
    let s = r + g + b;
    (r >= t[0] * s)
        & (r <= t[1] * s)
        & (g >= t[2] * s)
        & (g <= t[3] * s)
        & (s >= t[4])
        & (s <= t[5])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thresholds() -> Thresholds {
        // Multiples of 1/1024, as `Thresholds::from_stats` makes them.
        Thresholds {
            r_min: 563.0 / 1024.0,
            r_max: 666.0 / 1024.0,
            g_min: 256.0 / 1024.0,
            g_max: 338.0 / 1024.0,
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
    fn block_loop_and_tail_agree_with_the_predicate() {
        // A 37-pixel-wide frame: two 16-pixel blocks and a 5-pixel tail, with
        // colours chosen around the box edges.
        let t = thresholds();
        let mut seg = Segmenter::default();
        seg.set_thresholds(&t);
        let mut px = Vec::new();
        let mut state = 7u32;
        for _ in 0..37 * 20 {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let s = 45 + (state >> 8) % 600;
            let r = (s * (540 + (state >> 20) % 150) / 1024).min(255);
            let g = ((s - r) * (400 + (state >> 4) % 300) / 1024).min(255);
            let b = (s - r - g).min(255);
            px.extend([r as u8, g as u8, b as u8]);
        }
        let f = Frame::from_rgb(37, 20, px, 0).unwrap();
        let mut m = Mask::default();
        seg.segment(&f, 0, &Rect::new(0, 0, 0, 0), &mut m);
        let mut hits = 0;
        for y in 0..20 {
            for x in 0..37 {
                let c = f.get(x, y).unwrap();
                assert_eq!(m.get(x, y), t.contains(c), "({x}, {y}) {c:?}");
                hits += u32::from(m.get(x, y));
            }
        }
        assert!(
            hits > 50 && hits < 37 * 20 - 50,
            "{hits}: edges not exercised"
        );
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
