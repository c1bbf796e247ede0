//! Colour thresholds from patch statistics: a box in normalised
//! chromaticity (r = R/S, g = G/S, S = R+G+B) around the patch's mean, plus
//! a loose brightness band. Chromaticity does not change when the light only
//! gets brighter or dimmer, so the box stays valid from morning to evening;
//! the patch moves it when the light changes colour.

use super::config::VisionConfig;
use super::patch::PatchStats;
use serde::Serialize;

/// Which pixels count as parachute.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Thresholds {
    pub r_min: f64,
    pub r_max: f64,
    pub g_min: f64,
    pub g_max: f64,
    /// Inclusive band on S = R+G+B.
    pub sum_min: u16,
    pub sum_max: u16,
}

impl Thresholds {
    /// The box `mean ± max(sigmas·std, min_half_width)` on each of r and g,
    /// and S within the patch's mean sum ÷/× `max_brightness_ratio` (never
    /// below `min_brightness`).
    pub fn from_stats(stats: &PatchStats, config: &VisionConfig) -> Self {
        let half =
            |m: &super::config::ChannelMargin, std: f64| (m.sigmas * std).max(m.min_half_width);
        let mut hr = half(&config.margin_r, stats.std_r);
        let mut hg = half(&config.margin_g, stats.std_g);
        // A dim, noisy patch has a wide spread; a box that wide can swallow
        // the playa itself. The ground's colour is known (the scene median
        // beside the patch): if the box holds it, narrow the channel that
        // separates them best so the ground falls outside.
        let [sr, sg, sb] = stats.scene_rgb;
        let sum = sr + sg + sb;
        if sum > 0.0 {
            let (dr, dg) = (
                (stats.mean_r - sr / sum).abs(),
                (stats.mean_g - sg / sum).abs(),
            );
            // (A ground of the patch's own colour cannot be excluded.)
            if dr <= hr && dg <= hg && dr.max(dg) > 0.05 {
                if dr >= dg {
                    hr = 0.75 * dr;
                } else {
                    hg = 0.75 * dg;
                }
            }
        }
        let ratio = config.max_brightness_ratio;
        let lo = (stats.mean_sum / ratio).floor().clamp(0.0, 765.0) as u16;
        let hi = (stats.mean_sum * ratio).ceil().clamp(0.0, 765.0) as u16;
        Self {
            r_min: quantise_down(stats.mean_r - hr),
            r_max: quantise_up(stats.mean_r + hr),
            g_min: quantise_down(stats.mean_g - hg),
            g_max: quantise_up(stats.mean_g + hg),
            sum_min: lo.max(config.min_brightness).max(1),
            sum_max: hi,
        }
    }

    /// The reference predicate, in f64: the segmenter's f32 block loop
    /// must agree with it exactly for bounds on the 1/1024 grid.
    pub fn contains(&self, rgb: [u8; 3]) -> bool {
        let [r, g, b] = rgb.map(u32::from);
        let s = r + g + b;
        if s < u32::from(self.sum_min) || s > u32::from(self.sum_max) || s == 0 {
            return false;
        }
        let s = f64::from(s);
        let (cr, cg) = (f64::from(r), f64::from(g));
        // Compared as R >= r_min·S rather than R/S >= r_min, the same way the
        // segmenter does it, so (with bounds on the 1/1024 grid) no rounding
        // sits between them.
        cr >= self.r_min * s && cr <= self.r_max * s && cg >= self.g_min * s && cg <= self.g_max * s
    }
}

/// Chromaticity bounds are kept on a 1/1024 grid (rounded outward, clamped
/// to 0..=1): then `bound · S` is exact in f32 as well as f64, and the
/// vectorised segmenter and `contains` agree on every colour. The grid is
/// far finer than 8-bit pixels resolve.
const GRID: f64 = 1024.0;

fn quantise_down(v: f64) -> f64 {
    ((v * GRID).floor() / GRID).clamp(0.0, 1.0)
}

fn quantise_up(v: f64) -> f64 {
    ((v * GRID).ceil() / GRID).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::Frame;
    use crate::vision::patch::sample;

    #[test]
    fn box_from_a_uniform_patch_uses_the_minimum_half_width() {
        let cfg = VisionConfig::default();
        let f = Frame::filled(640, 480, [230, 110, 40], 0);
        let s = sample(&f, &cfg);
        let t = Thresholds::from_stats(&s, &cfg);
        let r = 230.0 / 380.0;
        // ±0.06, rounded outward to the 1/1024 grid.
        assert!(t.r_min <= r - 0.06 && t.r_min > r - 0.06 - 1.0 / 1024.0);
        assert!(t.r_max >= r + 0.06 && t.r_max < r + 0.06 + 1.0 / 1024.0);
        assert_eq!((t.r_min * 1024.0).fract(), 0.0);
        assert_eq!(t.sum_min, 95); // 380 / 4
        assert_eq!(t.sum_max, 765); // 380 · 4, clamped
        assert!(t.contains([230, 110, 40]));
        assert!(t.contains([115, 55, 20])); // half as bright: same chromaticity
        assert!(!t.contains([200, 185, 160])); // playa
        assert!(!t.contains([23, 11, 4])); // too dark to trust
    }

    #[test]
    fn the_box_never_swallows_the_ground_beside_the_patch() {
        let cfg = VisionConfig::default();
        let mut s = sample(&Frame::filled(640, 480, [230, 110, 40], 0), &cfg);
        s.std_r = 0.08; // a dim, noisy patch: 3 sigma reaches the playa
        s.scene_rgb = [164.0, 156.0, 141.0];
        let t = Thresholds::from_stats(&s, &cfg);
        assert!(!t.contains([164, 156, 141]), "{t:?}");
        assert!(t.contains([230, 110, 40]));
    }

    #[test]
    fn a_noisy_patch_widens_the_box() {
        let cfg = VisionConfig::default();
        let mut s = sample(&Frame::filled(640, 480, [230, 110, 40], 0), &cfg);
        s.std_r = 0.05;
        let t = Thresholds::from_stats(&s, &cfg);
        assert!((t.r_max - t.r_min - 0.3).abs() < 2.0 / 1024.0);
        assert!((t.g_max - t.g_min - 0.12).abs() < 2.0 / 1024.0);
    }
}
