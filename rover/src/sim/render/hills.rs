//! The distant hills around the lake bed: a silhouette band a few pixels
//! high sitting on the horizon, fixed to compass bearings (so it turns with
//! the rover), bluish-brown through the haze. Optionally an orange-ish blob
//! on them (thesis 4.2: the rover "spotted a suitable blob on the distant
//! range of hills"): always entirely above the horizon row, never part of
//! the parachute's truth. The field profile raises or lowers it
//! (`hill_blob_raise_deg`), down to below the horizon row.

use super::geometry::{CameraGeometry, PixelRect};
use super::lighting::{lerp, Light, Rgb};
use crate::geo::wrap_angle;

const HILL_ALBEDO: Rgb = [0.40, 0.37, 0.36];
const BLOB_ALBEDO: Rgb = [0.80, 0.33, 0.08];
/// Angular half-size of the blob, radians (about 3.4 x 0.75 degrees).
const BLOB_HALF_W: f64 = 0.030;
const BLOB_HALF_H: f64 = 0.0065;

/// Angular height of the hills (radians above the horizon) at a compass
/// bearing (radians): a few superposed ridges, never flat to the horizon.
fn profile(bearing: f64) -> f64 {
    let h = 0.010
        + 0.005 * (3.0 * bearing + 1.0).sin()
        + 0.003 * (7.0 * bearing + 2.3).sin()
        + 0.0015 * (19.0 * bearing + 0.4).sin();
    h.max(0.003)
}

/// An ellipse in pixel coordinates.
#[derive(Debug, Clone, Copy)]
pub struct Blob {
    pub cx: f64,
    pub cy: f64,
    pub half_w: f64,
    pub half_h: f64,
    pub rect: PixelRect,
    pub colour: Rgb,
}

impl Blob {
    #[inline]
    pub fn contains(&self, x: u32, y: u32) -> bool {
        let dx = (x as f64 - self.cx) / self.half_w;
        let dy = (y as f64 - self.cy) / self.half_h;
        dx * dx + dy * dy <= 1.0
    }
}

#[derive(Debug, Clone)]
pub struct Hills {
    /// First row of hill in each column (rows from it down to the ground).
    pub top: Vec<u32>,
    pub colour: Rgb,
    pub blob: Option<Blob>,
}

impl Hills {
    /// `heading_bearing` and `blob_bearing` are compass bearings in radians;
    /// `raise` (radians) moves the blob up from its nominal place.
    pub fn new(
        g: &CameraGeometry,
        light: &Light,
        heading_bearing: f64,
        blob_bearing: Option<f64>,
        raise: f64,
    ) -> Self {
        let horizon = g.horizon_row();
        let lit = light.shade(HILL_ALBEDO, [0.0, 0.0, 1.0], 0.6, true);
        let colour = lerp(lit, light.sky_horizon, 0.35);
        let blob = blob_bearing.and_then(|b| {
            let rel = wrap_angle(b - heading_bearing);
            if rel.abs() > 1.4 {
                return None;
            }
            let cx = g.column_of_relative_bearing(rel);
            let half_w = g.f * BLOB_HALF_W;
            let half_h = (g.f * BLOB_HALF_H).max(1.0);
            // Its lowest point a pixel above the horizon (all of it
            // sky-side), unless raised or lowered.
            let cy = horizon - 1.0 - half_h - g.f * raise.tan();
            let rect = PixelRect::covering(
                cx - half_w,
                cy - half_h,
                cx + half_w,
                cy + half_h,
                g.width,
                g.height,
            );
            if rect.is_empty() {
                return None;
            }
            let lit = light.shade(BLOB_ALBEDO, [0.0, 0.0, 1.0], 0.6, true);
            Some(Blob {
                cx,
                cy,
                half_w,
                half_h,
                rect,
                colour: lerp(lit, light.sky_horizon, 0.3),
            })
        });
        let top = (0..g.width)
            .map(|x| {
                let b = heading_bearing + g.relative_bearing_of_column(x as f64);
                let mut row = horizon - g.f * profile(b);
                if let Some(blob) = &blob {
                    // The blob lies on a hillside, not in the sky.
                    if (x as f64 - blob.cx).abs() <= blob.half_w + 2.0 {
                        row = row.min(blob.cy - blob.half_h - 2.0);
                    }
                }
                row.round().clamp(0.0, g.height as f64) as u32
            })
            .collect();
        Self { top, colour, blob }
    }
}
