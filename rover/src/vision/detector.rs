//! The per-frame pipeline: patch → drift check → thresholds → mask →
//! morphology → components → blobs. When the patch has drifted from its
//! reference, both colour boxes (the live patch's and the reference's) are
//! run and the scene decides between them (see `detect`). The detector owns
//! every buffer it needs and reuses them, so a frame allocates only its
//! result.

use super::config::VisionConfig;
use super::label::{Component, Labeler};
use super::morphology::Morphologist;
use super::patch::{self, PatchStats};
use super::segment::{Mask, Segmenter};
use super::threshold::Thresholds;
use super::VisionError;
use crate::devices::{Blob, BlobFrame, Frame};
use serde::Serialize;

/// Everything one frame produced, for the controller and for telemetry.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Detection {
    /// The blobs that passed the area filter, largest first.
    pub blobs: BlobFrame,
    /// The live patch as sampled from this frame.
    pub patch: PatchStats,
    /// Drift of the live patch from the reference (None without one).
    pub drift: Option<f64>,
    /// The thresholds used; None when the patch was unusable and there was
    /// no reference to fall back to (then there are no blobs either).
    pub thresholds: Option<Thresholds>,
    /// True when the live patch was rejected (shaded, occluded, too dark)
    /// and the thresholds came from the reference. A drift above the bound
    /// without a fallback means the patch drifted but the scene bore it out
    /// (the parachute is in the patch's light, e.g. both in the rover's
    /// shade with the sun ahead).
    pub fallback: bool,
    /// The cleaned mask, when `keep_mask` is set (for overlays).
    #[serde(skip)]
    pub mask: Option<Mask>,
}

/// The detector: a config and its scratch memory.
#[derive(Debug, Clone)]
pub struct Detector {
    config: VisionConfig,
    segmenter: Segmenter,
    mask: Mask,
    /// A second mask for when two colour boxes are tried on one frame.
    spare: Mask,
    morphologist: Morphologist,
    labeler: Labeler,
    /// Whether the previous frame fell back, to log changes only.
    was_fallback: bool,
}

impl Detector {
    pub fn new(config: VisionConfig) -> Result<Self, VisionError> {
        config.validate()?;
        Ok(Self {
            config,
            segmenter: Segmenter::default(),
            mask: Mask::default(),
            spare: Mask::default(),
            morphologist: Morphologist::default(),
            labeler: Labeler::default(),
            was_fallback: false,
        })
    }

    pub fn config(&self) -> &VisionConfig {
        &self.config
    }

    /// Replaces the configuration (e.g. a new calibration); buffers stay.
    pub fn set_config(&mut self, config: VisionConfig) -> Result<(), VisionError> {
        config.validate()?;
        self.config = config;
        Ok(())
    }

    /// Keep (or stop keeping) the cleaned mask in each `Detection`.
    pub fn set_keep_mask(&mut self, keep: bool) {
        self.config.keep_mask = keep;
    }

    /// The cleaned mask of the last frame (valid until the next `detect`).
    pub fn mask(&self) -> &Mask {
        &self.mask
    }

    /// Runs the pipeline on one frame.
    pub fn detect(&mut self, frame: &Frame) -> Result<Detection, VisionError> {
        let cfg = &self.config;
        if frame.width() != cfg.frame_width || frame.height() != cfg.frame_height {
            return Err(VisionError::FrameSize {
                width: cfg.frame_width,
                height: cfg.frame_height,
                got_width: frame.width(),
                got_height: frame.height(),
            });
        }
        let live = patch::sample(frame, cfg);
        let usable = live.valid_fraction() >= cfg.min_patch_valid_fraction;
        let reference = cfg.reference;
        let drift = reference.as_ref().map(|r| patch::drift(&live, r));
        let live_box = usable.then(|| Thresholds::from_stats(&live, cfg));
        let expected = reference.map(|r| patch::predict(&r, &live));
        let predicted = expected.map(|e| Thresholds::from_stats(&e, cfg));
        let max_drift = cfg.max_patch_drift;
        let (thresholds, fallback, blobs) = match (predicted, expected, drift, live_box) {
            (Some(predicted), Some(expected), Some(d), _)
                if live_box.is_none() || d > max_drift =>
            {
                let from_reference = self.find(frame, &predicted);
                // The patch moved against the ground. A shadow or something
                // over the patch does that, and so does the sun coming round
                // to the other side of the rover: the patch faces the camera,
                // so heading into a low sun leaves it in its own shade (and a
                // rover calibrated facing the sun turns it into full sun),
                // and the side of the canopy that the camera sees is lit the
                // same way. The patch's colour cannot tell these apart: shade
                // on the fabric is skylight without sun, whatever casts it.
                // The scene can. Both boxes are tried, and the largest blob
                // either finds is the parachute's best view in this frame;
                // its own mean colour says whose light it is in. The live
                // patch is kept only when that colour is nearer the live
                // patch's than the reference's (carried through the change of
                // light): a patch in its own shade measures the canopy it
                // stands for, a shadow over the patch alone does not. Nothing
                // found either way keeps the reference.
                match live_box.filter(|b| !b.contains(ground_colour(&live))) {
                    Some(live_box) => {
                        std::mem::swap(&mut self.mask, &mut self.spare);
                        let from_live = self.find(frame, &live_box);
                        let largest = [from_live.first(), from_reference.first()]
                            .into_iter()
                            .flatten()
                            .max_by_key(|b| b.area);
                        let nearer_live = largest.is_some_and(|b| {
                            chroma_distance(b.color, &live) < chroma_distance(b.color, &expected)
                        });
                        if nearer_live {
                            (Some(live_box), false, from_live)
                        } else {
                            std::mem::swap(&mut self.mask, &mut self.spare);
                            (Some(predicted), true, from_reference)
                        }
                    }
                    // Too dark to measure, or the colour of the ground (the
                    // fabric is covered, or a box from it would take the
                    // playa): nothing to try.
                    None => (Some(predicted), true, from_reference),
                }
            }
            (_, _, _, Some(t)) => {
                let blobs = self.find(frame, &t);
                (Some(t), false, blobs)
            }
            _ => {
                tracing::debug!(target: "vision", "no usable patch and no reference: no detection");
                self.mask.reset(frame.width(), frame.height());
                (None, false, Vec::new())
            }
        };
        // Logged when it starts and ends, not every frame; the start is a
        // warning so every console viewer hears of it.
        if fallback != self.was_fallback {
            let (d, valid) = (drift.unwrap_or(0.0), live.valid_fraction());
            if fallback {
                tracing::warn!(target: "vision", fallback, drift = d, valid_fraction = valid, "sample patch rejected: thresholds from the reference");
            } else {
                tracing::info!(target: "vision", fallback, drift = d, valid_fraction = valid, "sample patch accepted again");
            }
            self.was_fallback = fallback;
        }
        Ok(Detection {
            blobs: BlobFrame {
                width: frame.width(),
                height: frame.height(),
                blobs,
            },
            patch: live,
            drift,
            thresholds,
            fallback,
            mask: self.config.keep_mask.then(|| self.mask.clone()),
        })
    }

    /// Segments, cleans and labels `frame` with `t` into `self.mask`; the
    /// blobs that pass the area filter, largest first.
    fn find(&mut self, frame: &Frame, t: &Thresholds) -> Vec<Blob> {
        let cfg = &self.config;
        self.segmenter.set_thresholds(t);
        let top = cfg.ignore_above_row.unwrap_or(0);
        self.segmenter
            .segment(frame, top, &cfg.patch, &mut self.mask);
        self.morphologist.apply(cfg.morphology, &mut self.mask);
        self.labeler.label(&self.mask);
        let (lo, hi) = (cfg.min_area, cfg.max_area);
        let keep = move |c: &Component| c.area >= lo && c.area <= hi;
        self.labeler.measure_colour(frame, keep);
        let mut blobs: Vec<Blob> = self
            .labeler
            .components()
            .iter()
            .filter(|c| keep(c))
            .map(to_blob)
            .collect();
        // Stable: equal areas keep raster order, so output is repeatable.
        blobs.sort_by_key(|b: &Blob| std::cmp::Reverse(b.area));
        blobs
    }
}

/// Distance in chromaticity (r, g) between a blob's mean colour (packed
/// 0xRRGGBB) and a patch's mean.
fn chroma_distance(colour: u32, s: &PatchStats) -> f64 {
    let [r, g, b] = [colour >> 16, (colour >> 8) & 0xff, colour & 0xff].map(f64::from);
    let sum = (r + g + b).max(1.0);
    (r / sum - s.mean_r).hypot(g / sum - s.mean_g)
}

/// The ground's median colour beside the patch, as a pixel.
fn ground_colour(s: &PatchStats) -> [u8; 3] {
    s.scene_rgb.map(|v| v.round().clamp(0.0, 255.0) as u8)
}

fn to_blob(c: &Component) -> Blob {
    let (cx, cy) = c.centroid();
    Blob {
        centroid_x: cx,
        centroid_y: cy,
        area: c.area,
        left: c.left,
        top: c.top,
        right: c.right,
        bottom: c.bottom,
        color: c.mean_color(),
    }
}

/// A synthetic playa scene for the tests here and in `blobfinder`.
#[cfg(test)]
pub(crate) mod testing {
    use crate::devices::Frame;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    pub const GROUND: [f64; 3] = [200.0, 185.0, 160.0];
    pub const SKY: [f64; 3] = [160.0, 190.0, 225.0];
    pub const HILLS: [f64; 3] = [140.0, 120.0, 100.0];
    pub const ORANGE: [f64; 3] = [230.0, 110.0, 40.0];
    pub const HORIZON: u32 = 150;
    /// The parachute: centre and radii of an ellipse.
    pub const CHUTE: (f64, f64, f64, f64) = (320.0, 330.0, 45.0, 28.0);
    /// An orange rock on the hills, above the horizon.
    pub const HILL_BLOB: (f64, f64, f64, f64) = (150.0, 135.0, 20.0, 10.0);

    #[derive(Debug, Clone)]
    pub struct Scene {
        /// Light: per-channel gain on everything (brightness × white balance).
        pub gains: [f64; 3],
        /// Extra gain on the sample patch only (a shadow of the arm).
        pub patch_gains: [f64; 3],
        /// Extra gain on the parachute only (its visible side in shade).
        pub chute_gains: [f64; 3],
        /// Sensor noise, standard deviation per channel, 8-bit units.
        pub noise: f64,
        pub hill_blob: bool,
        pub seed: u64,
    }

    impl Default for Scene {
        fn default() -> Self {
            Self {
                gains: [1.0; 3],
                patch_gains: [1.0; 3],
                chute_gains: [1.0; 3],
                noise: 3.0,
                hill_blob: false,
                seed: 1,
            }
        }
    }

    pub fn inside(e: (f64, f64, f64, f64), x: u32, y: u32) -> bool {
        let dx = (f64::from(x) - e.0) / e.2;
        let dy = (f64::from(y) - e.1) / e.3;
        dx * dx + dy * dy <= 1.0
    }

    /// Area and centroid of the parachute as drawn.
    pub fn chute_truth() -> (u32, f64, f64) {
        let (mut n, mut sx, mut sy) = (0u32, 0.0, 0.0);
        for y in 0..480 {
            for x in 0..640 {
                if inside(CHUTE, x, y) {
                    n += 1;
                    sx += f64::from(x);
                    sy += f64::from(y);
                }
            }
        }
        (n, sx / f64::from(n), sy / f64::from(n))
    }

    pub fn render(s: &Scene) -> Frame {
        let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
        let normal = rand_distr::Normal::new(0.0, s.noise.max(1e-9)).unwrap();
        let (w, h) = (640u32, 480u32);
        let mut px = Vec::with_capacity((w * h * 3) as usize);
        for y in 0..h {
            for x in 0..w {
                let in_patch = (560..620).contains(&x) && (400..460).contains(&y);
                let on_chute = !in_patch && inside(CHUTE, x, y);
                let (base, shade) = if in_patch {
                    (ORANGE, 1.0)
                } else if on_chute {
                    // Folds: the fabric is brighter on one side, same colour.
                    (
                        ORANGE,
                        0.85 + 0.3 * (f64::from(x) - CHUTE.0 + CHUTE.2) / (2.0 * CHUTE.2),
                    )
                } else if s.hill_blob && inside(HILL_BLOB, x, y) {
                    (ORANGE, 0.9)
                } else if y < HORIZON - 30 {
                    (SKY, 1.0)
                } else if y < HORIZON {
                    (HILLS, 1.0)
                } else {
                    (GROUND, 1.0)
                };
                for (c, &b) in base.iter().enumerate() {
                    let mut v = b * shade * s.gains[c];
                    if in_patch {
                        v *= s.patch_gains[c];
                    }
                    if on_chute {
                        v *= s.chute_gains[c];
                    }
                    if s.noise > 0.0 {
                        v += rng.sample(normal);
                    }
                    px.push(v.round().clamp(0.0, 255.0) as u8);
                }
            }
        }
        Frame::from_rgb(w, h, px, s.seed).unwrap()
    }
}

#[cfg(test)]
mod tests {
    use super::testing::*;
    use super::*;
    use crate::vision::{Morphology, Rect};

    fn calibrated() -> VisionConfig {
        let mut cfg = VisionConfig::default();
        let noon = render(&Scene::default());
        cfg.reference = Some(patch::sample(&noon, &cfg));
        cfg
    }

    fn assert_chute(d: &Detection, what: &str) {
        let (area, cx, cy) = chute_truth();
        assert!(
            !d.blobs.blobs.is_empty(),
            "{what}: nothing found ({:?})",
            d.thresholds
        );
        let b = &d.blobs.blobs[0];
        assert!(
            (b.centroid_x - cx).abs() <= 2.0 && (b.centroid_y - cy).abs() <= 2.0,
            "{what}: centroid ({}, {}) vs ({cx}, {cy})",
            b.centroid_x,
            b.centroid_y
        );
        let rel = (f64::from(b.area) - f64::from(area)).abs() / f64::from(area);
        assert!(rel <= 0.05, "{what}: area {} vs {area}", b.area);
    }

    #[test]
    fn finds_the_parachute_from_morning_to_late_afternoon() {
        // Brightness ×0.3 (dawn, or a dark auto-exposure) … ×1.5 (clipping).
        for reference in [false, true] {
            let cfg = if reference {
                calibrated()
            } else {
                VisionConfig::default()
            };
            let mut det = Detector::new(cfg).unwrap();
            for k in [0.3, 0.45, 0.6, 0.8, 1.0, 1.2, 1.5] {
                let f = render(&Scene {
                    gains: [k; 3],
                    seed: (k * 100.0) as u64,
                    ..Scene::default()
                });
                let d = det.detect(&f).unwrap();
                let what = format!("brightness ×{k}, reference {reference}");
                assert_chute(&d, &what);
                assert_eq!(d.blobs.blobs.len(), 1, "{what}: {:?}", d.blobs.blobs);
                assert!(!d.fallback, "{what}: drift {:?}", d.drift);
            }
        }
    }

    #[test]
    fn reports_blob_geometry_and_colour() {
        let mut det = Detector::new(VisionConfig::default()).unwrap();
        let d = det.detect(&render(&Scene::default())).unwrap();
        let b = d.blobs.blobs[0];
        // The ellipse spans x 275..=365, y 302..=358; its one-pixel tips do
        // not survive the 3x3 opening.
        assert_eq!((b.left, b.right), (276, 364));
        assert_eq!((b.top, b.bottom), (303, 357));
        // Mean of the shaded orange: red dominant, blue low.
        let (r, g, bl) = (b.color >> 16, (b.color >> 8) & 0xff, b.color & 0xff);
        assert!(
            r > 200 && (90..130).contains(&g) && bl < 60,
            "{:06x}",
            b.color
        );
        assert_eq!((d.blobs.width, d.blobs.height), (640, 480));
        assert!(d.mask.is_none());
    }

    #[test]
    fn heavy_noise_and_specks_are_cleaned_up() {
        let mut f = render(&Scene {
            noise: 12.0,
            ..Scene::default()
        });
        // Orange specks scattered over the ground (glints, debris).
        let mut state = 12345u64;
        for _ in 0..400 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let x = (state >> 33) as u32 % 640;
            let y = 160 + (state >> 13) as u32 % 320;
            if inside(CHUTE, x, y) || (540..640).contains(&x) {
                continue;
            }
            let i = ((y * 640 + x) * 3) as usize;
            f.pixels_mut()[i..i + 3].copy_from_slice(&[230, 110, 40]);
        }
        let mut cfg = VisionConfig {
            min_area: 1,
            ..VisionConfig::default()
        };
        let d = Detector::new(cfg.clone()).unwrap().detect(&f).unwrap();
        assert_chute(&d, "noise");
        assert_eq!(d.blobs.blobs.len(), 1, "{:?}", &d.blobs.blobs[1..]);
        // Without the opening, the specks come through as blobs.
        cfg.morphology = Morphology::None;
        let d = Detector::new(cfg).unwrap().detect(&f).unwrap();
        assert!(d.blobs.blobs.len() > 100);
    }

    #[test]
    fn white_balance_shift_is_followed_by_the_patch() {
        let cfg = calibrated();
        let reference = cfg.reference.unwrap();
        let mut det = Detector::new(cfg.clone()).unwrap();
        for gains in [[0.8, 1.0, 1.3], [1.1, 0.85, 0.6], [0.7, 0.85, 1.2]] {
            let f = render(&Scene {
                gains,
                ..Scene::default()
            });
            let d = det.detect(&f).unwrap();
            assert!(!d.fallback, "{gains:?}: drift {:?}", d.drift);
            assert_chute(&d, &format!("white balance {gains:?}"));
            // Frozen calibration thresholds would have lost it: the point of the patch.
            let frozen = Thresholds::from_stats(&reference, &cfg);
            let (cx, cy) = (CHUTE.0 as u32, CHUTE.1 as u32);
            assert!(!frozen.contains(f.get(cx, cy).unwrap()), "{gains:?}");
        }
    }

    #[test]
    fn shadow_on_the_patch_falls_back_to_the_reference() {
        // The arm's shadow: the patch darker and bluer, the parachute in sun.
        let shadow = Scene {
            patch_gains: [0.3, 0.35, 0.5],
            ..Scene::default()
        };
        let f = render(&shadow);
        let mut det = Detector::new(calibrated()).unwrap();
        let d = det.detect(&f).unwrap();
        assert!(d.fallback, "drift {:?}", d.drift);
        assert!(d.drift.unwrap() > 0.5);
        assert_chute(&d, "shadow, fallback");
        assert_eq!(d.blobs.blobs.len(), 1);
        // Without a reference the thesis's failure happens: the shaded patch's
        // colour is not the parachute's, and the parachute is lost.
        let d = Detector::new(VisionConfig::default())
            .unwrap()
            .detect(&f)
            .unwrap();
        assert!(!d.fallback);
        assert!(
            d.blobs.blobs.iter().all(|b| b.area < 100),
            "{:?}",
            d.blobs.blobs
        );
        // Shadow gone: the live patch is used again.
        let d = det.detect(&render(&Scene::default())).unwrap();
        assert!(!d.fallback);
        assert_chute(&d, "after the shadow");
    }

    #[test]
    fn patch_and_parachute_in_the_same_shade_keep_the_live_patch() {
        // A low sun ahead: the patch (facing the camera) and the canopy's
        // side the camera sees are both in skylight only, the ground in sun.
        // The patch drifts exactly as under the arm's shadow above, but this
        // time it measures the parachute's light and the reference does not.
        let shade = [0.3, 0.35, 0.5];
        let f = render(&Scene {
            patch_gains: shade,
            chute_gains: shade,
            ..Scene::default()
        });
        let cfg = calibrated();
        let d = Detector::new(cfg.clone()).unwrap().detect(&f).unwrap();
        assert!(d.drift.unwrap() > cfg.max_patch_drift, "{:?}", d.drift);
        assert!(!d.fallback);
        assert_chute(&d, "patch and parachute in shade");
        // The reference alone would have lost it: the point of the check.
        let live = patch::sample(&f, &cfg);
        let frozen = Thresholds::from_stats(&patch::predict(&cfg.reference.unwrap(), &live), &cfg);
        let (cx, cy) = (CHUTE.0 as u32, CHUTE.1 as u32);
        assert!(!frozen.contains(f.get(cx, cy).unwrap()));
    }

    #[test]
    fn shadow_during_a_change_of_light_uses_the_predicted_patch() {
        // Late afternoon (dimmer, warmer) and the arm's shadow at once.
        let f = render(&Scene {
            gains: [0.7, 0.55, 0.4],
            patch_gains: [0.3, 0.35, 0.5],
            ..Scene::default()
        });
        let d = Detector::new(calibrated()).unwrap().detect(&f).unwrap();
        assert!(d.fallback);
        assert_chute(&d, "late light + shadow");
    }

    #[test]
    fn occluded_patch_without_reference_gives_no_thresholds() {
        let f = render(&Scene {
            patch_gains: [0.02; 3],
            ..Scene::default()
        });
        let d = Detector::new(VisionConfig::default())
            .unwrap()
            .detect(&f)
            .unwrap();
        assert!(d.thresholds.is_none() && d.blobs.blobs.is_empty());
        let d = Detector::new(calibrated()).unwrap().detect(&f).unwrap();
        assert!(d.fallback);
        assert_chute(&d, "occluded patch, reference");
    }

    #[test]
    fn nothing_above_the_horizon_is_reported() {
        let f = render(&Scene {
            hill_blob: true,
            ..Scene::default()
        });
        let d = Detector::new(VisionConfig::default())
            .unwrap()
            .detect(&f)
            .unwrap();
        assert_eq!(
            d.blobs.blobs.len(),
            2,
            "the hill blob is seen without a horizon"
        );
        let cfg = VisionConfig {
            ignore_above_row: Some(HORIZON),
            keep_mask: true,
            ..VisionConfig::default()
        };
        let d = Detector::new(cfg).unwrap().detect(&f).unwrap();
        assert_eq!(d.blobs.blobs.len(), 1);
        assert_chute(&d, "with horizon");
        assert!(d.blobs.blobs.iter().all(|b| b.top >= HORIZON));
        let mask = d.mask.unwrap();
        assert!((0..HORIZON).all(|y| mask.row(y).iter().all(|&w| w == 0)));
    }

    #[test]
    fn the_patch_itself_is_never_a_blob() {
        let f = Frame::filled(640, 480, [230, 110, 40], 0);
        let d = Detector::new(VisionConfig::default())
            .unwrap()
            .detect(&f)
            .unwrap();
        // Everything is orange: one blob, the frame minus the patch.
        assert_eq!(d.blobs.blobs.len(), 1);
        assert_eq!(d.blobs.blobs[0].area, 640 * 480 - 3600);
    }

    #[test]
    fn area_limits_filter_blobs() {
        let f = render(&Scene::default());
        let (area, _, _) = chute_truth();
        for (min, max, n) in [
            (1, area - 10, 0),
            (area + 10, area + 20, 0),
            (area - 200, area + 200, 1),
        ] {
            let cfg = VisionConfig {
                min_area: min,
                max_area: max,
                ..VisionConfig::default()
            };
            let d = Detector::new(cfg).unwrap().detect(&f).unwrap();
            assert_eq!(d.blobs.blobs.len(), n, "{min}..{max}");
        }
    }

    #[test]
    fn blobs_come_largest_first() {
        let mut f = Frame::filled(640, 480, [200, 185, 160], 0);
        for (x0, y0, s) in [(10u32, 10u32, 5u32), (100, 100, 20), (300, 50, 10)] {
            for y in y0..y0 + s {
                for x in x0..x0 + s {
                    let i = ((y * 640 + x) * 3) as usize;
                    f.pixels_mut()[i..i + 3].copy_from_slice(&[230, 110, 40]);
                }
            }
        }
        let mut cfg = VisionConfig::default();
        cfg.reference = Some(patch::sample(&render(&Scene::default()), &cfg));
        // The patch area of this frame is playa: fallback to the reference.
        let d = Detector::new(cfg).unwrap().detect(&f).unwrap();
        assert!(d.fallback);
        let areas: Vec<u32> = d.blobs.blobs.iter().map(|b| b.area).collect();
        assert_eq!(areas, [400, 100, 25]);
    }

    #[test]
    fn wrong_frame_size_is_an_error() {
        let mut det = Detector::new(VisionConfig::default()).unwrap();
        let e = det
            .detect(&Frame::filled(320, 240, [0, 0, 0], 0))
            .unwrap_err();
        assert_eq!(
            e,
            VisionError::FrameSize {
                width: 640,
                height: 480,
                got_width: 320,
                got_height: 240
            }
        );
        assert!(e.to_string().contains("320x240"));
        // A config for the small size works on it.
        let cfg = VisionConfig {
            frame_width: 320,
            frame_height: 240,
            patch: Rect::new(280, 200, 30, 30),
            ..VisionConfig::default()
        };
        assert!(Detector::new(cfg)
            .unwrap()
            .detect(&Frame::filled(320, 240, [0, 0, 0], 0))
            .is_ok());
    }

    #[test]
    fn config_validation_names_the_field() {
        type Change = Box<dyn Fn(&mut VisionConfig)>;
        let cases: Vec<(&str, Change)> = vec![
            ("patch", Box::new(|c| c.patch = Rect::new(600, 400, 60, 60))),
            ("patch", Box::new(|c| c.patch.width = 0)),
            ("margin_r.sigmas", Box::new(|c| c.margin_r.sigmas = 0.0)),
            (
                "margin_g.min_half_width",
                Box::new(|c| c.margin_g.min_half_width = -0.1),
            ),
            (
                "margin_r.min_half_width",
                Box::new(|c| c.margin_r.min_half_width = 0.7),
            ),
            ("min_area", Box::new(|c| c.min_area = c.max_area + 1)),
            ("min_area", Box::new(|c| c.min_area = 0)),
            (
                "ignore_above_row",
                Box::new(|c| c.ignore_above_row = Some(480)),
            ),
            (
                "max_patch_drift",
                Box::new(|c| c.max_patch_drift = f64::NAN),
            ),
            (
                "max_brightness_ratio",
                Box::new(|c| c.max_brightness_ratio = 0.5),
            ),
            ("min_brightness", Box::new(|c| c.min_brightness = 800)),
            ("frame_width", Box::new(|c| c.frame_width = 0)),
            (
                "min_patch_valid_fraction",
                Box::new(|c| c.min_patch_valid_fraction = 1.5),
            ),
            (
                "reference.mean_r",
                Box::new(|c| {
                    let mut r = calibrated().reference.unwrap();
                    r.mean_r = 2.0;
                    c.reference = Some(r);
                }),
            ),
        ];
        assert!(VisionConfig::default().validate().is_ok());
        assert!(calibrated().validate().is_ok());
        for (field, change) in cases {
            let mut c = VisionConfig::default();
            change(&mut c);
            let e = c.validate().unwrap_err();
            assert_eq!(e.field(), Some(field), "{e}");
            assert!(e.to_string().contains(field));
            assert!(Detector::new(c).is_err());
        }
    }

    #[test]
    fn config_file_round_trip_and_unknown_fields() {
        let cfg = calibrated();
        let text = toml::to_string(&cfg).unwrap();
        assert_eq!(VisionConfig::from_toml(&text).unwrap(), cfg);
        let partial = "morphology = \"close3x3\"\nignore_above_row = 150\n[patch]\nx = 500\ny = 400\nwidth = 40\nheight = 40\n";
        let c = VisionConfig::from_toml(partial).unwrap();
        assert_eq!(c.morphology, Morphology::Close3x3);
        assert_eq!(c.patch, Rect::new(500, 400, 40, 40));
        assert_eq!(c.min_area, VisionConfig::default().min_area);
        let e = VisionConfig::from_toml("min_aera = 3\n").unwrap_err();
        assert!(e.to_string().contains("min_aera"), "{e}");
        let e = VisionConfig::from_toml("[patch]\nx = 630\ny = 0\nwidth = 20\nheight = 5\n")
            .unwrap_err();
        assert_eq!(e.field(), Some("patch"));
    }
}
