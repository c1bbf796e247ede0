//! 3x3 opening and closing on the bit mask, done a word (64 pixels) at a
//! time: a 3x3 square is separable, so a horizontal pass (shift left and
//! right with the neighbouring word's edge bit) then a vertical pass (AND or
//! OR of three rows) gives the same result as the 2-D operator.
//!
//! Borders follow OpenCV's default (outside the image counts as set for
//! erosion and clear for dilation), so a blob cut by the frame edge is not
//! eaten from that side and the results compare pixel for pixel.

use super::config::Morphology;
use super::segment::Mask;

/// Scratch masks, kept between frames.
#[derive(Debug, Clone, Default)]
pub struct Morphologist {
    a: Mask,
    b: Mask,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Op {
    Erode,
    Dilate,
}

impl Morphologist {
    /// Applies `op` to `mask` in place.
    pub fn apply(&mut self, op: Morphology, mask: &mut Mask) {
        let (w, h) = (mask.width(), mask.height());
        for m in [&mut self.a, &mut self.b] {
            if m.width() != w || m.height() != h {
                m.reset(w, h);
            }
        }
        match op {
            Morphology::None => {}
            Morphology::Open3x3 => {
                pass(Op::Erode, mask, &mut self.a, &mut self.b);
                pass(Op::Dilate, &self.b, &mut self.a, mask);
            }
            Morphology::Close3x3 => {
                pass(Op::Dilate, mask, &mut self.a, &mut self.b);
                pass(Op::Erode, &self.b, &mut self.a, mask);
            }
        }
    }
}

/// One 3x3 erosion or dilation: `src` → horizontal → `tmp` → vertical → `dst`.
fn pass(op: Op, src: &Mask, tmp: &mut Mask, dst: &mut Mask) {
    let wpr = src.words_per_row();
    let h = src.height() as usize;
    if wpr == 0 || h == 0 {
        return;
    }
    let last = src.last_word_mask();
    // What lies beyond the left and right edges.
    let outside: u64 = if op == Op::Erode { 1 } else { 0 };
    for (s, t) in src
        .words()
        .chunks_exact(wpr)
        .zip(tmp.words_mut().chunks_exact_mut(wpr))
    {
        for j in 0..wpr {
            // Padding bits of the last word act as "outside" too.
            let cur = if j + 1 == wpr && op == Op::Erode {
                s[j] | !last
            } else {
                s[j]
            };
            let prev_top = if j == 0 { outside } else { s[j - 1] >> 63 };
            let next_low = if j + 1 == wpr { outside } else { s[j + 1] & 1 };
            let left = cur << 1 | prev_top; // bit x holds pixel x-1
            let right = cur >> 1 | next_low << 63; // bit x holds pixel x+1
            t[j] = match op {
                Op::Erode => cur & left & right,
                Op::Dilate => cur | left | right,
            };
        }
        t[wpr - 1] &= last;
    }
    let t = tmp.words();
    let d = dst.words_mut();
    for y in 0..h {
        let row = &t[y * wpr..(y + 1) * wpr];
        let up = (y > 0).then(|| &t[(y - 1) * wpr..y * wpr]);
        let down = (y + 1 < h).then(|| &t[(y + 1) * wpr..(y + 2) * wpr]);
        let out = &mut d[y * wpr..(y + 1) * wpr];
        for j in 0..wpr {
            let (u, dn) = match op {
                // A missing row is "outside": all set for erosion, clear for dilation.
                Op::Erode => (
                    up.map_or(u64::MAX, |r| r[j]),
                    down.map_or(u64::MAX, |r| r[j]),
                ),
                Op::Dilate => (up.map_or(0, |r| r[j]), down.map_or(0, |r| r[j])),
            };
            out[j] = match op {
                Op::Erode => row[j] & u & dn,
                Op::Dilate => row[j] | u | dn,
            };
        }
        out[wpr - 1] &= last;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(m: &Mask) -> Vec<String> {
        (0..m.height())
            .map(|y| {
                (0..m.width())
                    .map(|x| if m.get(x, y) { '#' } else { '.' })
                    .collect()
            })
            .collect()
    }

    /// Straightforward 2-D definition to check the word version against.
    fn naive(op: Morphology, m: &Mask) -> Mask {
        let one = |src: &Mask, erode: bool| {
            let mut out = Mask::new(src.width(), src.height());
            for y in 0..src.height() as i64 {
                for x in 0..src.width() as i64 {
                    let mut acc = erode;
                    for dy in -1..=1 {
                        for dx in -1..=1 {
                            let (nx, ny) = (x + dx, y + dy);
                            let inside = nx >= 0
                                && ny >= 0
                                && nx < src.width() as i64
                                && ny < src.height() as i64;
                            let v = if inside {
                                src.get(nx as u32, ny as u32)
                            } else {
                                erode
                            };
                            acc = if erode { acc && v } else { acc || v };
                        }
                    }
                    out.set(x as u32, y as u32, acc);
                }
            }
            out
        };
        match op {
            Morphology::None => m.clone(),
            Morphology::Open3x3 => one(&one(m, true), false),
            Morphology::Close3x3 => one(&one(m, false), true),
        }
    }

    #[test]
    fn open_removes_single_pixel_noise_and_keeps_a_square() {
        let mut m = Mask::from_text(&[
            "#.........",
            "......#...",
            "..####....",
            "..####..#.",
            "..####....",
            "..####....",
            "..........",
        ]);
        Morphologist::default().apply(Morphology::Open3x3, &mut m);
        assert_eq!(
            text(&m),
            [
                "..........",
                "..........",
                "..####....",
                "..####....",
                "..####....",
                "..####....",
                "..........",
            ]
        );
    }

    #[test]
    fn close_fills_a_pinhole() {
        let mut m = Mask::from_text(&[
            ".......", ".......", "..###..", "..#.#..", "..###..", ".......", ".......",
        ]);
        Morphologist::default().apply(Morphology::Close3x3, &mut m);
        assert!(m.get(3, 3));
        assert_eq!(m.count_ones(), 9);
    }

    #[test]
    fn word_version_matches_the_definition_across_word_edges_and_borders() {
        // Pseudo-random masks 130 wide: three words, a partial last one.
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        for trial in 0..20 {
            let mut m = Mask::new(130, 9);
            for y in 0..9 {
                for x in 0..130 {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    // Denser masks so erosion keeps something.
                    m.set(x, y, state % 10 < 6 + trial % 4);
                }
            }
            for op in [Morphology::Open3x3, Morphology::Close3x3, Morphology::None] {
                let mut ours = m.clone();
                Morphologist::default().apply(op, &mut ours);
                assert_eq!(text(&ours), text(&naive(op, &m)), "{op:?} trial {trial}");
            }
        }
    }
}
