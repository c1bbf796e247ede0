//! The sky: a gradient from a pale, hazy horizon (warmer with a low sun) to
//! a deeper blue overhead. It depends only on a ray's elevation, and with no
//! camera roll that is the same along a row, so it is computed per row.

use super::geometry::CameraGeometry;
use super::lighting::{lerp, Light, Rgb};

/// The sky colour of every row (rows that see the ground get the horizon's).
pub fn sky_rows(g: &CameraGeometry, light: &Light) -> Vec<Rgb> {
    g.row_v
        .iter()
        .map(|&v| {
            let v = v as f64;
            let dz = -g.sin_t - v * g.cos_t;
            let level = g.cos_t - v * g.sin_t;
            let elevation = dz.atan2(level).max(0.0);
            let t = (elevation / std::f64::consts::FRAC_PI_2).sqrt() as f32;
            lerp(light.sky_horizon, light.sky_zenith, t.min(1.0))
        })
        .collect()
}
