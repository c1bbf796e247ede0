//! Connected components (8-connectivity) of a bit mask, with area,
//! bounding box, centroid and mean colour. Run-based: each row's runs of set
//! bits are found a word at a time, runs touching a run of the row above
//! (overlapping or diagonal) are merged with union-find, and statistics are
//! summed per run (closed forms, no per-pixel work) then per component.
//! Only the colour sum touches pixels, and only for components that pass
//! the area filter.

use super::segment::Mask;
use crate::devices::Frame;

/// One connected component.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Component {
    pub area: u32,
    /// Inclusive bounding box.
    pub left: u32,
    pub top: u32,
    pub right: u32,
    pub bottom: u32,
    pub sum_x: u64,
    pub sum_y: u64,
    /// Sum of R, G, B over the component; zero until `measure_colour`.
    pub sum_rgb: [u64; 3],
}

impl Component {
    pub fn centroid(&self) -> (f64, f64) {
        let a = f64::from(self.area.max(1));
        (self.sum_x as f64 / a, self.sum_y as f64 / a)
    }

    /// Mean colour packed as 0xRRGGBB.
    pub fn mean_color(&self) -> u32 {
        let a = u64::from(self.area.max(1));
        let c = self.sum_rgb.map(|s| ((s + a / 2) / a).min(255) as u32);
        c[0] << 16 | c[1] << 8 | c[2]
    }
}

/// A horizontal run of set pixels, `x0..=x1` on row `y`.
#[derive(Debug, Clone, Copy)]
struct Run {
    y: u32,
    x0: u32,
    x1: u32,
}

/// The labeller and its buffers, kept between frames.
#[derive(Debug, Clone, Default)]
pub struct Labeler {
    runs: Vec<Run>,
    parent: Vec<u32>,
    /// Component index of each run (after `label`).
    run_component: Vec<u32>,
    components: Vec<Component>,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        // Path halving: keeps trees flat without a second loop.
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = parent[i as usize];
    }
    i
}

/// Merges two sets; the smaller run index stays root so components come out
/// in raster order of their first pixel.
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra < rb {
        parent[rb as usize] = ra;
    } else if rb < ra {
        parent[ra as usize] = rb;
    }
}

impl Labeler {
    /// Labels `mask`; components in raster order of their first pixel.
    pub fn label(&mut self, mask: &Mask) -> &[Component] {
        self.runs.clear();
        self.parent.clear();
        let mut prev_row = 0..0; // runs of the row above
        for y in 0..mask.height() {
            let start = self.runs.len();
            extract_runs(mask.row(y), y, &mut self.runs);
            let cur_row = start..self.runs.len();
            for i in cur_row.clone() {
                self.parent.push(i as u32);
            }
            // Two cursors over the sorted runs of both rows.
            let mut p = prev_row.start;
            for i in cur_row.clone() {
                let cur = self.runs[i];
                while p < prev_row.end && self.runs[p].x1 + 1 < cur.x0 {
                    p += 1;
                }
                let mut q = p;
                while q < prev_row.end && self.runs[q].x0 <= cur.x1 + 1 {
                    union(&mut self.parent, i as u32, q as u32);
                    q += 1;
                }
            }
            prev_row = cur_row;
        }

        self.components.clear();
        self.run_component.clear();
        self.run_component.resize(self.runs.len(), u32::MAX);
        for i in 0..self.runs.len() {
            let root = find(&mut self.parent, i as u32) as usize;
            // Roots come first in their set, so the root's slot is filled
            // before any other member asks for it.
            let c = if root == i {
                self.components.push(Component {
                    left: u32::MAX,
                    top: u32::MAX,
                    ..Component::default()
                });
                (self.components.len() - 1) as u32
            } else {
                self.run_component[root]
            };
            self.run_component[i] = c;
            let r = self.runs[i];
            let comp = &mut self.components[c as usize];
            let len = r.x1 - r.x0 + 1;
            comp.area += len;
            comp.left = comp.left.min(r.x0);
            comp.right = comp.right.max(r.x1);
            comp.top = comp.top.min(r.y);
            comp.bottom = comp.bottom.max(r.y);
            // Σ x over x0..=x1 = (x0 + x1)·len / 2, always an integer.
            comp.sum_x += (u64::from(r.x0) + u64::from(r.x1)) * u64::from(len) / 2;
            comp.sum_y += u64::from(r.y) * u64::from(len);
        }
        &self.components
    }

    pub fn components(&self) -> &[Component] {
        &self.components
    }

    /// Sums colour from `frame` (the one the mask came from) for the
    /// components `keep` selects; the others keep a zero colour.
    pub fn measure_colour(&mut self, frame: &Frame, keep: impl Fn(&Component) -> bool) {
        let wanted: Vec<bool> = self.components.iter().map(&keep).collect();
        if !wanted.iter().any(|&k| k) {
            return;
        }
        let w = frame.width() as usize;
        let px = frame.pixels();
        for (r, &c) in self.runs.iter().zip(&self.run_component) {
            if !wanted[c as usize] {
                continue;
            }
            let i = (r.y as usize * w + r.x0 as usize) * 3;
            let j = (r.y as usize * w + r.x1 as usize + 1) * 3;
            let mut s = [0u64; 3];
            for p in px[i..j].chunks_exact(3) {
                s[0] += u64::from(p[0]);
                s[1] += u64::from(p[1]);
                s[2] += u64::from(p[2]);
            }
            let comp = &mut self.components[c as usize];
            for (total, part) in comp.sum_rgb.iter_mut().zip(s) {
                *total += part;
            }
        }
    }
}

/// Appends the runs of one mask row, left to right. Run starts are set bits
/// whose left neighbour is clear, ends set bits whose right neighbour is
/// clear; both are found for 64 pixels at once.
fn extract_runs(row: &[u64], y: u32, runs: &mut Vec<Run>) {
    let mut open = 0u32;
    let mut carry = 0u64; // top bit of the previous word
    for (j, &w) in row.iter().enumerate() {
        let next_low = row.get(j + 1).map_or(0, |n| n & 1);
        let mut starts = w & !(w << 1 | carry);
        let mut ends = w & !(w >> 1 | next_low << 63);
        carry = w >> 63;
        let base = j as u32 * 64;
        while starts | ends != 0 {
            let bit = (starts | ends).trailing_zeros();
            let b = 1u64 << bit;
            if starts & b != 0 {
                open = base + bit;
                starts &= !b;
            }
            if ends & b != 0 {
                runs.push(Run {
                    y,
                    x0: open,
                    x1: base + bit,
                });
                ends &= !b;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn label(rows: &[&str]) -> Vec<Component> {
        Labeler::default().label(&Mask::from_text(rows)).to_vec()
    }

    #[test]
    fn diagonal_pixels_join_under_8_connectivity() {
        let c = label(&["#...", ".#..", "..#.", "...#"]);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].area, 4);
        assert_eq!((c[0].left, c[0].top, c[0].right, c[0].bottom), (0, 0, 3, 3));
        assert_eq!(c[0].centroid(), (1.5, 1.5));
    }

    #[test]
    fn separate_shapes_with_areas_boxes_and_centroids() {
        let c = label(&[
            "##....#", "##....#", "......#", "..###..", "..#.#..", "..###..",
        ]);
        assert_eq!(c.len(), 3);
        assert_eq!(c[0].area, 4);
        assert_eq!(c[0].centroid(), (0.5, 0.5));
        assert_eq!(c[1].area, 3);
        assert_eq!((c[1].left, c[1].top, c[1].right, c[1].bottom), (6, 0, 6, 2));
        assert_eq!(c[1].centroid(), (6.0, 1.0));
        // A ring: the hole does not count, the centroid is its centre.
        assert_eq!(c[2].area, 8);
        assert_eq!((c[2].left, c[2].top, c[2].right, c[2].bottom), (2, 3, 4, 5));
        assert_eq!(c[2].centroid(), (3.0, 4.0));
    }

    #[test]
    fn a_u_shape_merges_two_earlier_labels() {
        // The two arms get different provisional sets; the bottom row joins
        // them (the case two-pass labelling needs its equivalence table for).
        let c = label(&["#...#", "#...#", "#####"]);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].area, 9);
        let c = label(&["#.#.#.#", "#.#.#.#", ".#...#.", "...#..."]);
        // Diagonal steps join the first two and the last two columns; the
        // lone pixel below touches neither diagonal pair.
        assert_eq!(c.len(), 3, "{c:?}");
    }

    #[test]
    fn runs_across_word_boundaries() {
        let mut m = Mask::new(200, 3);
        for x in 60..140 {
            m.set(x, 1, true);
        }
        m.set(128, 0, true); // touches from above
        m.set(140, 2, true); // diagonal at the far end
        m.set(199, 2, true); // last pixel, alone
        let c = Labeler::default().label(&m).to_vec();
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].area, 82);
        assert_eq!((c[0].left, c[0].right), (60, 140));
        assert_eq!(c[1].area, 1);
        assert_eq!(c[1].left, 199);
    }

    #[test]
    fn colour_is_the_mean_over_the_component() {
        let m = Mask::from_text(&["##..", "...."]);
        let mut px = vec![0u8; 4 * 2 * 3];
        px[..6].copy_from_slice(&[200, 100, 0, 100, 50, 11]);
        let f = Frame::from_rgb(4, 2, px, 0).unwrap();
        let mut l = Labeler::default();
        l.label(&m);
        l.measure_colour(&f, |_| true);
        assert_eq!(l.components()[0].mean_color(), 0x964B06);
    }

    #[test]
    fn empty_and_full_masks() {
        assert!(label(&["....", "...."]).is_empty());
        let c = label(&["####", "####"]);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].area, 8);
    }
}
