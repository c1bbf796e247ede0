//! The playa: pale tan-grey mud, textured at two scales (crust polygons
//! and broad patches), seen through haze that grows with distance. The
//! texture is fixed to the ground (world coordinates), so it slides past as
//! the rover drives, and it comes from the run's seed: one lake bed per run.

use super::float_to_index;
use super::lighting::{Light, Rgb};
use super::noise::lattice;

/// Texture tile side, cells; the tile repeats every 256 x 0.3 = 76.8 m.
const TILE: usize = 256;
/// Cell size of the fine texture (crust polygons), metres.
const FINE_M: f32 = 0.3;
/// The coarse texture (broad patches) has 16 lattice cells per tile (4.8 m).
const COARSE_CELLS: usize = 16;
/// Playa albedo.
const ALBEDO: Rgb = [0.60, 0.55, 0.47];
/// Haze: half the ground's contrast is gone after this many metres.
const HAZE_M: f32 = 2500.0;

/// The frame's origin snaps to a multiple of the tile, so the texture does
/// not jump when the origin moves.
pub const PERIOD_M: f64 = TILE as f64 * FINE_M as f64;

/// Both octaves in one tile, as signed bytes side by side, so one bilinear
/// fetch of four small cells gives both (and the tile stays in cache).
#[derive(Debug, Clone)]
pub struct GroundTexture {
    cells: Vec<[i8; 2]>,
}

impl GroundTexture {
    pub fn new(seed: u64) -> Self {
        let fine_key = seed ^ 0x6A09_E667_F3BC_C908;
        let coarse_key = seed ^ 0xBB67_AE85_84CA_A73B;
        let step = TILE / COARSE_CELLS;
        // The coarse lattice wraps, so the tile stays seamless.
        let coarse = |i: usize, j: usize| {
            lattice(
                coarse_key,
                (i % COARSE_CELLS) as i64,
                (j % COARSE_CELLS) as i64,
            )
        };
        let cells = (0..TILE * TILE)
            .map(|k| {
                let (x, y) = (k % TILE, k / TILE);
                let fine = lattice(fine_key, x as i64, y as i64);
                let (ci, cj) = (x / step, y / step);
                let (fx, fy) = (
                    (x % step) as f32 / step as f32,
                    (y % step) as f32 / step as f32,
                );
                let a = coarse(ci, cj) + (coarse(ci + 1, cj) - coarse(ci, cj)) * fx;
                let b = coarse(ci, cj + 1) + (coarse(ci + 1, cj + 1) - coarse(ci, cj + 1)) * fx;
                let c = a + (b - a) * fy;
                [(fine * 127.0) as i8, (c * 127.0) as i8]
            })
            .collect();
        Self { cells }
    }

    /// Bilinear (fine, coarse) values at (x, y) metres, each in [-1, 1].
    #[inline(always)]
    fn sample(&self, x: f32, y: f32) -> (f32, f32) {
        const INV_FINE: f32 = 1.0 / FINE_M;
        // Frame-relative coordinates are small; an offset of many whole
        // tiles makes the ones behind the origin positive too.
        let x = x * INV_FINE + (TILE * 1024) as f32;
        let y = y * INV_FINE + (TILE * 1024) as f32;
        // Rounding x - 0.5 is (near enough) flooring x; the masks wrap the tile.
        let (xi, yi) = (float_to_index(x - 0.5), float_to_index(y - 0.5));
        let (fx, fy) = (
            (x - xi as f32).clamp(0.0, 1.0),
            (y - yi as f32).clamp(0.0, 1.0),
        );
        const MASK: usize = TILE - 1;
        let (x0, y0) = (xi & MASK, yi & MASK);
        let (x1, y1) = ((x0 + 1) & MASK, (y0 + 1) & MASK);
        let c = &self.cells;
        let (p, q, r, s) = (
            c[y0 * TILE + x0],
            c[y0 * TILE + x1],
            c[y1 * TILE + x0],
            c[y1 * TILE + x1],
        );
        let lerp2 = |k: usize| {
            let a = p[k] as f32 + (q[k] as f32 - p[k] as f32) * fx;
            let b = r[k] as f32 + (s[k] as f32 - r[k] as f32) * fx;
            (a + (b - a) * fy) * (1.0 / 127.0)
        };
        (lerp2(0), lerp2(1))
    }
}

/// What a ground row needs, computed per frame: the colour of a pixel is
/// `texture * scale + offset` (sunlit or in shadow), the offset being haze.
#[derive(Debug, Clone, Copy)]
pub struct GroundRow {
    /// Texture contrast left at this distance (far texture would alias).
    pub fine_amp: f32,
    pub coarse_amp: f32,
    pub lit_scale: Rgb,
    pub shadow_scale: Rgb,
    pub offset: Rgb,
}

impl GroundRow {
    pub fn new(forward_m: f32, light: &Light) -> Self {
        let haze = 1.0 - (-forward_m / HAZE_M * std::f32::consts::LN_2).exp();
        let keep = 1.0 - 0.8 * haze;
        let up = [0.0, 0.0, 1.0];
        Self {
            fine_amp: 0.10 / (1.0 + forward_m / 12.0),
            coarse_amp: 0.07 / (1.0 + forward_m / 400.0),
            lit_scale: light.shade(ALBEDO, up, 1.0, true).map(|c| c * keep),
            shadow_scale: light.shade(ALBEDO, up, 1.0, false).map(|c| c * keep),
            offset: light.sky_horizon.map(|c| c * 0.8 * haze),
        }
    }
}

/// The texture factor at (x, y) metres (frame-relative).
#[inline(always)]
pub fn texture(tex: &GroundTexture, row: &GroundRow, x: f32, y: f32) -> f32 {
    let (fine, coarse) = tex.sample(x, y);
    1.0 + row.fine_amp * fine + row.coarse_amp * coarse
}

/// The ground's colour with texture factor `t`.
#[inline(always)]
pub fn colour(row: &GroundRow, t: f32, sunlit: bool) -> Rgb {
    let s = if sunlit {
        &row.lit_scale
    } else {
        &row.shadow_scale
    };
    [
        t * s[0] + row.offset[0],
        t * s[1] + row.offset[1],
        t * s[2] + row.offset[2],
    ]
}

/// Texture factors of a whole row whose ground point at column x is
/// `(bx, by) + lateral[x] * (rx, ry)`. The texture is sampled at every
/// other column and interpolated between: a crust cell is many pixels wide
/// up close and its contrast is faded out far away, so nothing shows, and
/// the ground costs half as much.
#[allow(clippy::too_many_arguments)]
pub fn texture_row(
    tex: &GroundTexture,
    row: &GroundRow,
    base: (f32, f32),
    s: f32,
    col_u: &[f32],
    right: (f32, f32),
    out: &mut [f32],
) {
    let n = out.len().min(col_u.len());
    let at = |x: usize| {
        let lat = s * col_u[x];
        texture(tex, row, base.0 + lat * right.0, base.1 + lat * right.1)
    };
    let mut x = 0;
    while x < n {
        out[x] = at(x);
        x += 2;
    }
    let mut x = 1;
    while x < n {
        out[x] = if x + 1 < n {
            0.5 * (out[x - 1] + out[x + 1])
        } else {
            at(x)
        };
        x += 2;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texture_is_seeded_and_continuous() {
        let a = GroundTexture::new(1);
        let b = GroundTexture::new(1);
        let c = GroundTexture::new(2);
        assert_eq!(a.cells, b.cells);
        assert_ne!(a.cells, c.cells);
        let (p, q) = (a.sample(10.2, 5.5), a.sample(10.203, 5.5));
        assert!(
            (p.0 - q.0).abs() < 0.05 && (p.1 - q.1).abs() < 0.01,
            "{p:?} {q:?}"
        );
        let far = a.sample(-3.7, -1000.2);
        assert!((-1.0..=1.0).contains(&far.0) && (-1.0..=1.0).contains(&far.1));
        // Seamless: one tile further is the same texture.
        let period = PERIOD_M as f32;
        let (r, t) = (a.sample(3.3, 7.1), a.sample(3.3 + period, 7.1));
        assert!(
            (r.0 - t.0).abs() < 1e-3 && (r.1 - t.1).abs() < 1e-3,
            "{r:?} {t:?}"
        );
    }
}
