//! Pinhole geometry of the rover's camera over a flat lake bed.
//!
//! World frame: x = East, y = North, z = up, metres; the camera sits at the
//! rover's position, `mount_height_m` above the ground, looking along the
//! rover's heading and tilted down by `tilt`. Pixels are square with focal
//! length `f = (width / 2) / tan(hfov / 2)` pixels; pixel (x, y) (column,
//! row, from the top-left) has its centre at image coordinates
//! `u = (x - cx) / f`, `v = (y - cy) / f` with `cx = (width - 1) / 2`,
//! `cy = (height - 1) / 2`, and its ray is `fwd + u * right - v * up`.
//!
//! A ray is level when its vertical component `-sin(tilt) - v cos(tilt)` is
//! zero, so the horizon is the straight row `horizon_row = cy - f tan(tilt)`
//! (above the centre when the camera looks down). Below it, every ray of a
//! row meets the ground at the same forward distance, which is why ground
//! distances are precomputed per row and ray directions per column.

use crate::geo::Point;
use crate::sim::scenario::CameraParams;

/// What depends only on the camera's settings, computed once.
#[derive(Debug, Clone)]
pub struct CameraGeometry {
    pub width: usize,
    pub height: usize,
    pub f: f64,
    pub cx: f64,
    pub cy: f64,
    pub height_m: f64,
    pub sin_t: f64,
    pub cos_t: f64,
    /// `u` of each column.
    pub col_u: Vec<f32>,
    /// `v` of each row.
    pub row_v: Vec<f32>,
    /// For rows that see the ground: the ray parameter where it meets the
    /// ground (`height / -dz`), else `None`. With an unnormalised ray, the
    /// ground point is `camera + s * ray`.
    pub row_s: Vec<Option<f32>>,
    /// Forward (along the heading) ground distance of each ground row.
    pub row_forward: Vec<f32>,
}

impl CameraGeometry {
    pub fn new(c: &CameraParams) -> Self {
        let width = c.width.max(1) as usize;
        let height = c.height.max(1) as usize;
        let f = (width as f64 / 2.0) / (c.hfov_deg.clamp(1.0, 179.0).to_radians() / 2.0).tan();
        let cx = (width as f64 - 1.0) / 2.0;
        let cy = (height as f64 - 1.0) / 2.0;
        let tilt = c.tilt_deg.to_radians();
        let (sin_t, cos_t) = tilt.sin_cos();
        let height_m = c.mount_height_m.max(0.01);
        let col_u = (0..width).map(|x| ((x as f64 - cx) / f) as f32).collect();
        let row_v: Vec<f32> = (0..height).map(|y| ((y as f64 - cy) / f) as f32).collect();
        let mut row_s = Vec::with_capacity(height);
        let mut row_forward = Vec::with_capacity(height);
        for &v in &row_v {
            let v = v as f64;
            let dz = -sin_t - v * cos_t;
            if dz < -1e-9 {
                let s = height_m / -dz;
                row_s.push(Some(s as f32));
                row_forward.push((s * (cos_t - v * sin_t)) as f32);
            } else {
                row_s.push(None);
                row_forward.push(f32::INFINITY);
            }
        }
        Self {
            width,
            height,
            f,
            cx,
            cy,
            height_m,
            sin_t,
            cos_t,
            col_u,
            row_v,
            row_s,
            row_forward,
        }
    }

    /// The (fractional) row of the horizon: `cy - f tan(tilt)`.
    pub fn horizon_row(&self) -> f64 {
        self.cy - self.f * self.sin_t / self.cos_t
    }

    /// Image column of a level direction `rel` radians to the right of the
    /// heading (ignoring rows, which a level direction does not change).
    pub fn column_of_relative_bearing(&self, rel: f64) -> f64 {
        // A level ray has horizontal components (1 / cos t) forward and u right.
        self.cx + self.f * rel.tan() / self.cos_t
    }

    /// Bearing to the right of the heading of a level ray through column `x`.
    pub fn relative_bearing_of_column(&self, x: f64) -> f64 {
        (((x - self.cx) / self.f) * self.cos_t).atan()
    }
}

/// Where the camera is and which way it looks, for one frame.
#[derive(Debug, Clone, Copy)]
pub struct Pose {
    /// Camera centre (x, y) relative to `origin`, and z.
    pub eye: [f64; 3],
    pub fwd: [f64; 3],
    pub right: [f64; 3],
    pub up: [f64; 3],
    /// Horizontal unit vectors of the heading and of its right.
    pub heading_h: [f64; 2],
    pub right_h: [f64; 2],
}

impl Pose {
    /// `heading` in the internal convention (radians, 0 = East, CCW).
    /// Coordinates are taken relative to `origin` so that single-precision
    /// per-pixel arithmetic keeps centimetres far from the UTM origin.
    pub fn new(g: &CameraGeometry, rover: Point, heading: f64, origin: Point) -> Self {
        let (sh, ch) = heading.sin_cos();
        let (st, ct) = (g.sin_t, g.cos_t);
        Self {
            eye: [rover.x - origin.x, rover.y - origin.y, g.height_m],
            fwd: [ch * ct, sh * ct, -st],
            right: [sh, -ch, 0.0],
            up: [ch * st, sh * st, ct],
            heading_h: [ch, sh],
            right_h: [sh, -ch],
        }
    }

    /// The unnormalised ray through image coordinates (u, v).
    #[inline]
    pub fn ray(&self, u: f64, v: f64) -> [f64; 3] {
        [
            self.fwd[0] + u * self.right[0] - v * self.up[0],
            self.fwd[1] + u * self.right[1] - v * self.up[1],
            self.fwd[2] + u * self.right[2] - v * self.up[2],
        ]
    }

    /// Projects a world point (relative to `origin`, z up) to fractional
    /// pixel coordinates and its depth along the optical axis; `None` when
    /// it is behind the camera (or too close to its plane to matter).
    pub fn project(&self, g: &CameraGeometry, p: [f64; 3]) -> Option<(f64, f64, f64)> {
        let d = [p[0] - self.eye[0], p[1] - self.eye[1], p[2] - self.eye[2]];
        let depth = dot(d, self.fwd);
        if depth < 0.05 {
            return None;
        }
        let x = g.cx + g.f * dot(d, self.right) / depth;
        let y = g.cy - g.f * dot(d, self.up) / depth;
        Some((x, y, depth))
    }
}

#[inline]
pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// A pixel rectangle, half-open: columns `x0..x1`, rows `y0..y1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct PixelRect {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl PixelRect {
    #[inline]
    pub fn contains(&self, x: u32, y: u32) -> bool {
        x >= self.x0 && x < self.x1 && y >= self.y0 && y < self.y1
    }

    pub fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }

    /// The pixels a fractional box touches, clipped to a `w` x `h` frame.
    pub fn covering(x_min: f64, y_min: f64, x_max: f64, y_max: f64, w: usize, h: usize) -> Self {
        let clip = |v: f64, hi: usize| v.clamp(0.0, hi as f64) as u32;
        Self {
            x0: clip(x_min.floor(), w),
            y0: clip(y_min.floor(), h),
            x1: clip(x_max.ceil() + 1.0, w),
            y1: clip(y_max.ceil() + 1.0, h),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn horizon_follows_tilt_and_field_of_view() {
        let c = CameraParams::default();
        let g = CameraGeometry::new(&c);
        let expect = 239.5 - 320.0 / 30f64.to_radians().tan() * c.tilt_deg.to_radians().tan();
        assert!((g.horizon_row() - expect).abs() < 1e-9);
        // Rows above the horizon see no ground, rows below do.
        let h = g.horizon_row();
        assert!(g.row_s[h.floor() as usize].is_none());
        assert!(g.row_s[h.ceil() as usize].is_some());
        // The bottom row sees the ground closest.
        let last = g.row_forward[g.height - 1];
        assert!(last > 0.5 && last < 3.0, "{last}");
    }

    #[test]
    fn projection_inverts_the_ground_rays() {
        let g = CameraGeometry::new(&CameraParams::default());
        let pose = Pose::new(&g, Point::new(0.0, 0.0), 0.7, Point::new(0.0, 0.0));
        let (x, y) = (400usize, 300usize);
        let s = g.row_s[y].expect("ground row") as f64;
        let d = pose.ray(g.col_u[x] as f64, g.row_v[y] as f64);
        let p = [s * d[0], s * d[1], pose.eye[2] + s * d[2]];
        assert!(p[2].abs() < 1e-6);
        let (px, py, _) = pose.project(&g, p).expect("in front");
        assert!((px - x as f64).abs() < 1e-3 && (py - y as f64).abs() < 1e-3);
        let behind = [-5.0 * pose.heading_h[0], -5.0 * pose.heading_h[1], 0.0];
        assert!(pose.project(&g, behind).is_none());
    }
}
