//! The adaptive sample patch (thesis 3.1): statistics of the parachute
//! fabric mounted in the corner of the view, the scene around it, and the
//! drift check that tells a change of light from a shadow on the patch.
//!
//! Why the scene: a change of light (sun height, haze, the camera's auto
//! white balance) scales each channel of the patch and of the ground alike
//! (the diagonal, von Kries model), so `ln(patch / ground)` per channel
//! stays put. A shadow of the arm on the patch only (thesis 4.2) darkens and
//! blue-shifts the patch but not the ground, and moves that ratio. Comparing
//! the patch alone with its reference could not tell these apart.

use super::config::VisionConfig;
use crate::devices::Frame;
use serde::{Deserialize, Serialize};

/// Every `SCENE_STEP`-th pixel of every `SCENE_STEP`-th row is sampled for
/// the ground's colour: a median over ~5000 pixels is steady and costs
/// a few microseconds.
const SCENE_STEP: usize = 8;

/// What the patch looked like in one frame, and the ground around it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatchStats {
    /// Pixels in the patch rectangle.
    pub pixels: u32,
    /// Those bright enough (sum >= `min_brightness`) to have a chromaticity.
    pub valid_pixels: u32,
    /// Mean R, G, B over all patch pixels.
    pub mean_rgb: [f64; 3],
    /// Mean R+G+B over the valid pixels.
    pub mean_sum: f64,
    /// Mean and standard deviation of r = R/(R+G+B) over the valid pixels.
    pub mean_r: f64,
    pub std_r: f64,
    /// Mean and standard deviation of g = G/(R+G+B) over the valid pixels.
    pub mean_g: f64,
    pub std_g: f64,
    /// Per-channel median of the ground (the segmented region, sparsely
    /// sampled, without the patch): the context the drift check needs.
    pub scene_rgb: [f64; 3],
}

impl PatchStats {
    /// Field-level sanity for a reference read from a file: `Err((field, why))`.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if self.pixels == 0 {
            return Err(("pixels", "must be at least 1".into()));
        }
        if self.valid_pixels == 0 || self.valid_pixels > self.pixels {
            return Err((
                "valid_pixels",
                format!("must be 1..={}, got {}", self.pixels, self.valid_pixels),
            ));
        }
        let channel = |v: f64| v.is_finite() && (0.0..=255.0).contains(&v);
        if !self.mean_rgb.iter().all(|&v| channel(v)) {
            return Err((
                "mean_rgb",
                format!("{:?} is not three values in 0..=255", self.mean_rgb),
            ));
        }
        if !self.scene_rgb.iter().all(|&v| channel(v)) {
            return Err((
                "scene_rgb",
                format!("{:?} is not three values in 0..=255", self.scene_rgb),
            ));
        }
        if !(self.mean_sum.is_finite() && (0.0..=765.0).contains(&self.mean_sum)) {
            return Err((
                "mean_sum",
                format!("must be in 0..=765, got {}", self.mean_sum),
            ));
        }
        for (field, v) in [("mean_r", self.mean_r), ("mean_g", self.mean_g)] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err((field, format!("a chromaticity must be in 0..=1, got {v}")));
            }
        }
        for (field, v) in [("std_r", self.std_r), ("std_g", self.std_g)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((field, format!("must be finite and not negative, got {v}")));
            }
        }
        Ok(())
    }

    /// Fraction of the patch bright enough to measure.
    pub fn valid_fraction(&self) -> f64 {
        if self.pixels == 0 {
            0.0
        } else {
            f64::from(self.valid_pixels) / f64::from(self.pixels)
        }
    }
}

/// Samples the patch and the scene. The caller has checked the frame size
/// against the config, so the rectangle is inside the frame.
pub fn sample(frame: &Frame, config: &VisionConfig) -> PatchStats {
    let w = frame.width() as usize;
    let px = frame.pixels();
    let rect = config.patch;
    let min_sum = u32::from(config.min_brightness);

    let mut total = [0u64; 3];
    let (mut n, mut sum_s) = (0u32, 0u64);
    let (mut sr, mut sg, mut srr, mut sgg) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for y in rect.y as usize..rect.bottom() as usize {
        let row = &px[(y * w + rect.x as usize) * 3..(y * w + rect.right() as usize) * 3];
        for p in row.chunks_exact(3) {
            let (r, g, b) = (u32::from(p[0]), u32::from(p[1]), u32::from(p[2]));
            total[0] += u64::from(r);
            total[1] += u64::from(g);
            total[2] += u64::from(b);
            let s = r + g + b;
            if s < min_sum.max(1) {
                continue;
            }
            n += 1;
            sum_s += u64::from(s);
            let cr = f64::from(r) / f64::from(s);
            let cg = f64::from(g) / f64::from(s);
            sr += cr;
            sg += cg;
            srr += cr * cr;
            sgg += cg * cg;
        }
    }
    let pixels = (rect.area()).min(u64::from(u32::MAX)) as u32;
    let mean_rgb = total.map(|t| t as f64 / f64::from(pixels.max(1)));
    let (mean_sum, mean_r, std_r, mean_g, std_g) = if n == 0 {
        (0.0, 0.0, 0.0, 0.0, 0.0)
    } else {
        let k = f64::from(n);
        let (mr, mg) = (sr / k, sg / k);
        // Clamp: rounding can make the variance a hair below zero.
        let vr = (srr / k - mr * mr).max(0.0);
        let vg = (sgg / k - mg * mg).max(0.0);
        (sum_s as f64 / k, mr, vr.sqrt(), mg, vg.sqrt())
    };
    PatchStats {
        pixels,
        valid_pixels: n,
        mean_rgb,
        mean_sum,
        mean_r,
        std_r,
        mean_g,
        std_g,
        scene_rgb: scene_median(frame, config),
    }
}

/// Per-channel median of a sparse grid over the segmented region.
fn scene_median(frame: &Frame, config: &VisionConfig) -> [f64; 3] {
    let w = frame.width() as usize;
    let h = frame.height() as usize;
    let px = frame.pixels();
    let mut hist = [[0u32; 256]; 3];
    let mut count = 0u32;
    let top = config.ignore_above_row.unwrap_or(0) as usize;
    // Start half a step in so a 640-wide frame is sampled symmetrically.
    for y in (top + SCENE_STEP / 2..h).step_by(SCENE_STEP) {
        for x in (SCENE_STEP / 2..w).step_by(SCENE_STEP) {
            if config.patch.contains(x as u32, y as u32) {
                continue;
            }
            let i = (y * w + x) * 3;
            for c in 0..3 {
                hist[c][px[i + c] as usize] += 1;
            }
            count += 1;
        }
    }
    if count == 0 {
        // A frame too small for the grid: fall back to its first pixel row.
        let row = &px[..w * 3];
        for p in row.chunks_exact(3) {
            for c in 0..3 {
                hist[c][p[c] as usize] += 1;
            }
            count += 1;
        }
    }
    hist.map(|hc| {
        let half = count.div_ceil(2);
        let mut acc = 0;
        for (v, &k) in hc.iter().enumerate() {
            acc += k;
            if acc >= half {
                return v as f64;
            }
        }
        255.0
    })
}

/// ln(patch / scene) per channel; +1 keeps a black channel finite.
fn log_ratio(s: &PatchStats) -> [f64; 3] {
    [0, 1, 2].map(|c| ((s.mean_rgb[c] + 1.0) / (s.scene_rgb[c] + 1.0)).ln())
}

/// How much the patch changed relative to the scene since the reference:
/// the largest per-channel |change of ln(patch / scene)|. 0 under any
/// uniform change of light or white balance; ~1 or more when a shadow
/// falls on the patch only.
pub fn drift(live: &PatchStats, reference: &PatchStats) -> f64 {
    let (a, b) = (log_ratio(live), log_ratio(reference));
    (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f64::max)
}

/// What the patch would look like now if it were not shaded: the reference
/// carried through the change of light that the scene has seen since
/// calibration (per-channel gains `live scene / reference scene`).
pub fn predict(reference: &PatchStats, live: &PatchStats) -> PatchStats {
    let gain = [0, 1, 2].map(|c| (live.scene_rgb[c] + 1.0) / (reference.scene_rgb[c] + 1.0));
    let (r, g) = (reference.mean_r, reference.mean_g);
    let b = (1.0 - r - g).max(0.0);
    // A pixel of chromaticity (r, g, b) and sum S becomes (gr·r, gg·g, gb·b)·S.
    let scaled = [gain[0] * r, gain[1] * g, gain[2] * b];
    let s = scaled.iter().sum::<f64>().max(f64::EPSILON);
    PatchStats {
        mean_rgb: [0, 1, 2].map(|c| (reference.mean_rgb[c] * gain[c]).min(255.0)),
        mean_sum: (reference.mean_sum * s).min(765.0),
        mean_r: scaled[0] / s,
        mean_g: scaled[1] / s,
        scene_rgb: live.scene_rgb,
        ..*reference
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame_with_patch(ground: [u8; 3], patch: [u8; 3]) -> (Frame, VisionConfig) {
        let cfg = VisionConfig::default();
        let mut f = Frame::filled(640, 480, ground, 0);
        let w = 640usize;
        let px = f.pixels_mut();
        for y in 400..460 {
            for x in 560..620 {
                px[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&patch);
            }
        }
        (f, cfg)
    }

    #[test]
    fn stats_of_a_uniform_patch() {
        let (f, cfg) = frame_with_patch([200, 185, 160], [230, 110, 40]);
        let s = sample(&f, &cfg);
        assert_eq!(s.pixels, 3600);
        assert_eq!(s.valid_pixels, 3600);
        assert_eq!(s.mean_rgb, [230.0, 110.0, 40.0]);
        assert!((s.mean_r - 230.0 / 380.0).abs() < 1e-9);
        assert!((s.mean_g - 110.0 / 380.0).abs() < 1e-9);
        assert!(s.std_r < 1e-6 && s.std_g < 1e-6);
        assert_eq!(s.scene_rgb, [200.0, 185.0, 160.0]);
        assert!(s.validate().is_ok());
    }

    #[test]
    fn dark_patch_pixels_are_not_valid() {
        let (f, cfg) = frame_with_patch([200, 185, 160], [10, 5, 2]);
        let s = sample(&f, &cfg);
        assert_eq!(s.valid_pixels, 0);
        assert_eq!(s.valid_fraction(), 0.0);
    }

    #[test]
    fn drift_ignores_uniform_light_but_sees_a_shadow() {
        let (f, cfg) = frame_with_patch([200, 185, 160], [230, 110, 40]);
        let reference = sample(&f, &cfg);
        // Dimmer, warmer light on everything.
        let (f2, _) = frame_with_patch([120, 93, 56], [138, 55, 14]);
        let live = sample(&f2, &cfg);
        assert!(
            drift(&live, &reference) < 0.05,
            "{}",
            drift(&live, &reference)
        );
        // Shadow on the patch only: darker and bluer.
        let (f3, _) = frame_with_patch([200, 185, 160], [70, 40, 30]);
        let shaded = sample(&f3, &cfg);
        assert!(drift(&shaded, &reference) > 0.8);
        // Predicting through the first change of light recovers the patch.
        let p = predict(&reference, &live);
        assert!(
            (p.mean_r - live.mean_r).abs() < 0.01,
            "{} {}",
            p.mean_r,
            live.mean_r
        );
        assert!((p.mean_g - live.mean_g).abs() < 0.01);
        assert!((p.mean_sum - live.mean_sum).abs() / live.mean_sum < 0.03);
    }
}
