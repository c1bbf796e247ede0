//! The vision benchmark set: camera frames across a mission, generated
//! deterministically from a seed, each with the parachute's true pixels, and
//! the scoring of a detector's largest blob against that truth.
//!
//! The set is what `bench_vision` measures both pipelines on and what the
//! vision tests sample, so accuracy cannot regress unnoticed. Frames are
//! described by [`VisionCase`] (cheap) and rendered on demand by
//! [`VisionCase::render`] — 500 images are never stored. Each case draws
//! from its own seed: the parachute 2–60 m away (log-uniform, so the near
//! and far ends both get frames), anywhere across the field of view and up
//! to a few degrees beyond its edges (partly out of view), in the morning,
//! at noon or in the late afternoon, with the hills' orange distractor, the
//! arm in view, sensor noise of 2–10 counts and, for half of the frames,
//! JPEG compression at the camera stream's quality. A share of the cases
//! has no parachute at all, only distractors, so that precision means
//! something.
//!
//! Scoring ([`score_frame`], [`Tally`]) looks at the largest blob only, as
//! the controller does: a detection is correct when its centroid lies on a
//! true parachute pixel.

use super::render::{Renderer, SceneSetup, TruthMask};
use super::scenario::{ArmInView, CameraParams, ImageEdge, LightingParams};
use crate::devices::{Blob, Frame};
use crate::geo::Point;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// JPEG quality of the camera stream the operator sees (the backend's
/// encoder uses the same value); frames with `jpeg` set are compressed at it.
pub const JPEG_QUALITY: u8 = 80;

/// The three lights of a field day. Each case jitters its light a little
/// around one of them; calibration is done once per light, as a team does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DayLight {
    Morning,
    Noon,
    LateAfternoon,
}

impl DayLight {
    pub const ALL: [DayLight; 3] = [DayLight::Morning, DayLight::Noon, DayLight::LateAfternoon];

    pub fn name(self) -> &'static str {
        match self {
            DayLight::Morning => "morning",
            DayLight::Noon => "noon",
            DayLight::LateAfternoon => "late_afternoon",
        }
    }

    /// The nominal sun of this light.
    pub fn lighting(self) -> LightingParams {
        let (sun_elevation_deg, sun_azimuth_deg) = match self {
            DayLight::Morning => (12.0, 80.0),
            DayLight::Noon => (72.0, 180.0),
            DayLight::LateAfternoon => (12.0, 280.0),
        };
        LightingParams {
            sun_elevation_deg,
            sun_azimuth_deg,
        }
    }

    /// The scene a team calibrates from in this light: the parachute 6 m
    /// dead ahead, nothing else in view, the nominal sun.
    pub fn calibration_scene(self) -> SceneSetup {
        SceneSetup {
            lighting: self.lighting(),
            ..SceneSetup::default()
        }
        .with_cansat_at(6.0, 0.0)
    }
}

/// One frame of the set, before rendering.
#[derive(Debug, Clone, PartialEq)]
pub struct VisionCase {
    /// Position in the set (also the frame index the noise is drawn for).
    pub index: u64,
    pub light: DayLight,
    pub scene: SceneSetup,
    /// Where the parachute was put, if anywhere: distance (m) and angle to
    /// the right of the heading (degrees).
    pub placed: Option<(f64, f64)>,
    /// Compress the frame at [`JPEG_QUALITY`] (through the caller's codec).
    pub jpeg: bool,
    /// Seed of the renderer (ground texture and noise).
    pub seed: u64,
}

/// The whole set: `with_parachute` frames with the parachute placed in view
/// or partly out of it, then `without` frames of distractors only. The same
/// `seed` always gives the same cases.
pub fn vision_set(seed: u64, with_parachute: usize, without: usize) -> Vec<VisionCase> {
    (0..with_parachute + without)
        .map(|i| VisionCase::generate(seed, i as u64, i < with_parachute))
        .collect()
}

impl VisionCase {
    /// Case `index` of the set drawn from `seed`.
    pub fn generate(seed: u64, index: u64, parachute: bool) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let light = DayLight::ALL[rng.random_range(0..3)];
        let nominal = light.lighting();
        let lighting = LightingParams {
            sun_elevation_deg: nominal.sun_elevation_deg + rng.random_range(-4.0..4.0),
            sun_azimuth_deg: nominal.sun_azimuth_deg + rng.random_range(-10.0..10.0),
        };
        let camera = CameraParams {
            noise_sigma: rng.random_range(2.0..10.0),
            ..CameraParams::default()
        };
        let mut scene = SceneSetup {
            camera,
            lighting,
            rover: Point::new(
                rng.random_range(-500.0..500.0),
                rng.random_range(-500.0..500.0),
            ),
            heading: rng.random_range(0.0..std::f64::consts::TAU),
            ..SceneSetup::default()
        };
        let o = &mut scene.options;
        o.hill_blob = rng.random_bool(0.4);
        o.hill_blob_bearing_deg =
            crate::geo::heading_to_bearing_deg(scene.heading) + rng.random_range(-25.0..25.0);
        if rng.random_bool(0.2) {
            o.arm_in_view = ArmInView::Always;
            o.arm_edge = if rng.random_bool(0.5) {
                ImageEdge::Top
            } else {
                ImageEdge::Bottom
            };
        }
        o.chute_offset_m = if rng.random_bool(0.5) {
            rng.random_range(0.0..0.5)
        } else {
            0.0
        };
        o.chute_offset_bearing_deg = rng.random_range(0.0..360.0);
        let jpeg = rng.random_bool(0.5);
        let half_fov = camera.hfov_deg / 2.0;
        let placed = parachute.then(|| {
            // Log-uniform distance 2-60 m.
            let d = (2f64.ln() + rng.random::<f64>() * (60f64.ln() - 2f64.ln())).exp();
            // One in eight straddles a side edge of the view.
            let right = if rng.random_bool(0.125) {
                let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                side * (half_fov + rng.random_range(-2.0..3.0))
            } else {
                rng.random_range(-0.9 * half_fov..0.9 * half_fov)
            };
            (d, right)
        });
        if let Some((d, right)) = placed {
            scene = scene.with_cansat_at(d, right.to_radians());
        }
        VisionCase {
            index,
            light,
            scene,
            placed,
            jpeg,
            seed: seed.wrapping_add(index),
        }
    }

    /// Renders the case: the frame as the detector gets it (compressed with
    /// `jpeg` when the case asks for it) and the true parachute pixels.
    pub fn render(&self, mask: &mut TruthMask, jpeg: &mut dyn FnMut(&Frame, u8) -> Frame) -> Frame {
        let mut r = Renderer::new(&self.scene.camera, self.seed);
        let (frame, _) = r.render_with_mask(&self.scene, self.index, mask);
        if self.jpeg {
            jpeg(&frame, JPEG_QUALITY)
        } else {
            frame
        }
    }
}

/// Frames whose true parachute is smaller than this many pixels count as
/// "no parachute to find" for recall (a detector's `min_area` is 20 px by
/// default), though a detection on them is still correct.
pub const MIN_FINDABLE_PX: u32 = 20;

/// The verdict on one frame's largest blob.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameScore {
    /// The truth has a findable parachute.
    pub findable: bool,
    /// The detector reported a blob.
    pub detected: bool,
    /// ... and its centroid lies on a parachute pixel.
    pub correct: bool,
    /// For correct detections: distance from the true centroid, px.
    pub centroid_err_px: Option<f64>,
    /// For correct detections: |area − true area| / true area, %.
    pub area_err_pct: Option<f64>,
}

/// Scores the largest blob (`None`: nothing detected) against the mask.
pub fn score_frame(largest: Option<&Blob>, truth: &TruthMask) -> FrameScore {
    let area = truth.count();
    let findable = area >= MIN_FINDABLE_PX;
    let Some(b) = largest else {
        return FrameScore {
            findable,
            detected: false,
            correct: false,
            centroid_err_px: None,
            area_err_pct: None,
        };
    };
    let correct = truth.contains_point(b.centroid_x, b.centroid_y);
    let (mut sx, mut sy) = (0.0, 0.0);
    if correct {
        for y in 0..truth.height() {
            for x in 0..truth.width() {
                if truth.get(x, y) {
                    sx += f64::from(x);
                    sy += f64::from(y);
                }
            }
        }
    }
    let n = f64::from(area);
    FrameScore {
        findable,
        detected: true,
        correct,
        centroid_err_px: correct.then(|| (b.centroid_x - sx / n).hypot(b.centroid_y - sy / n)),
        area_err_pct: correct.then(|| (f64::from(b.area) - n).abs() / n * 100.0),
    }
}

/// Scores summed over frames.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tally {
    pub frames: usize,
    pub findable: usize,
    pub detections: usize,
    pub correct: usize,
    /// Correct detections on findable frames (what recall counts).
    pub found: usize,
    pub centroid_err_px: Vec<f64>,
    pub area_err_pct: Vec<f64>,
}

impl Tally {
    pub fn add(&mut self, s: &FrameScore) {
        self.frames += 1;
        self.findable += usize::from(s.findable);
        self.detections += usize::from(s.detected);
        self.correct += usize::from(s.correct);
        self.found += usize::from(s.correct && s.findable);
        self.centroid_err_px.extend(s.centroid_err_px);
        self.area_err_pct.extend(s.area_err_pct);
    }

    /// Correct detections / detections (1 when nothing was detected).
    pub fn precision(&self) -> f64 {
        if self.detections == 0 {
            1.0
        } else {
            self.correct as f64 / self.detections as f64
        }
    }

    /// Findable parachutes found / findable parachutes (1 when none).
    pub fn recall(&self) -> f64 {
        if self.findable == 0 {
            1.0
        } else {
            self.found as f64 / self.findable as f64
        }
    }

    pub fn median_centroid_err_px(&self) -> Option<f64> {
        median(&self.centroid_err_px)
    }

    pub fn median_area_err_pct(&self) -> Option<f64> {
        median(&self.area_err_pct)
    }
}

fn median(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    Some(s[s.len() / 2])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::{sample_patch, Detector, VisionConfig};

    /// Every `SAMPLE_STEP`-th case of the benchmark set (seed 17, 500 + 100,
    /// as `bench_vision` uses): 25 frames with the parachute, 5 without.
    const SEED: u64 = 17;
    const SAMPLE_STEP: usize = 20;

    fn jpeg_round_trip(frame: &Frame, quality: u8) -> Frame {
        let mut out = Vec::new();
        jpeg_encoder::Encoder::new(&mut out, quality)
            .encode(
                frame.pixels(),
                frame.width() as u16,
                frame.height() as u16,
                jpeg_encoder::ColorType::Rgb,
            )
            .expect("jpeg encodes");
        let img = image::load_from_memory_with_format(&out, image::ImageFormat::Jpeg)
            .expect("jpeg decodes")
            .into_rgb8();
        Frame::from_rgb(frame.width(), frame.height(), img.into_raw(), frame.index)
            .expect("same size")
    }

    #[test]
    fn the_set_is_deterministic_and_covers_what_it_promises() {
        let a = vision_set(SEED, 500, 100);
        assert_eq!(a, vision_set(SEED, 500, 100));
        assert_eq!(a.len(), 600);
        let placed: Vec<(f64, f64)> = a.iter().filter_map(|c| c.placed).collect();
        assert_eq!(placed.len(), 500);
        assert!(placed.iter().all(|&(d, _)| (2.0..=60.0).contains(&d)));
        assert!(placed.iter().any(|&(d, _)| d < 3.0) && placed.iter().any(|&(d, _)| d > 50.0));
        // Some straddle the edge of the 60° view.
        assert!(placed.iter().filter(|&&(_, r)| r.abs() > 29.0).count() >= 20);
        for light in DayLight::ALL {
            assert!(
                a.iter().filter(|c| c.light == light).count() >= 150,
                "{light:?}"
            );
        }
        let share = |f: &dyn Fn(&VisionCase) -> bool| a.iter().filter(|c| f(c)).count();
        assert!(share(&|c| c.jpeg) >= 250);
        assert!(share(&|c| c.scene.options.hill_blob) >= 200);
        assert!(share(&|c| c.scene.arm_in_view()) >= 90);
        assert!(a[500..].iter().all(|c| c.scene.cansat.is_none()));
    }

    #[test]
    fn the_truth_mask_is_the_rendered_truth() {
        let case = VisionCase::generate(SEED, 3, true);
        let mut r = Renderer::new(&case.scene.camera, case.seed);
        let mut mask = TruthMask::default();
        let (frame, truth) = r.render_with_mask(&case.scene, case.index, &mut mask);
        assert_eq!(
            (mask.width(), mask.height()),
            (frame.width(), frame.height())
        );
        assert_eq!(mask.count(), truth.parachute_area_px);
        // Same frame with and without the mask.
        assert_eq!(r.render(&case.scene, case.index).0, frame);
        if let Some((cx, cy)) = truth.parachute_centroid {
            let b = Blob {
                centroid_x: cx,
                centroid_y: cy,
                area: truth.parachute_area_px,
                left: 0,
                top: 0,
                right: 0,
                bottom: 0,
                color: 0,
            };
            let s = score_frame(Some(&b), &mask);
            assert!(s.correct || !mask.contains_point(cx, cy));
            if s.correct {
                assert!(s.centroid_err_px.expect("scored") < 1e-9);
                assert_eq!(s.area_err_pct, Some(0.0));
            }
        }
        // Off the parachute is a wrong detection.
        let off = Blob {
            centroid_x: 5.0,
            centroid_y: 5.0,
            area: 100,
            left: 0,
            top: 0,
            right: 10,
            bottom: 10,
            color: 0,
        };
        assert!(!score_frame(Some(&off), &mask).correct);
    }

    /// Our detector on a sample of the benchmark set, scored against the
    /// renderer's truth. Floors sit a little under what the full set
    /// measures (`bench_vision`), so a real regression fails here.
    #[test]
    fn our_detector_keeps_its_precision_and_recall_on_a_sample_of_the_set() {
        let cases = vision_set(SEED, 500, 100);
        let mut detectors: Vec<(DayLight, Detector)> = DayLight::ALL
            .iter()
            .map(|&l| {
                let mut config = VisionConfig {
                    ignore_above_row: Some(95),
                    ..VisionConfig::default()
                };
                let mut r = Renderer::new(&CameraParams::default(), 1);
                let (clean, _) = r.render(&l.calibration_scene(), 0);
                config.reference = Some(sample_patch(&clean, &config));
                (l, Detector::new(config).expect("config"))
            })
            .collect();
        let mut tally = Tally::default();
        let mut mask = TruthMask::default();
        let mut codec = jpeg_round_trip;
        let mut misses = Vec::new();
        for case in cases.iter().step_by(SAMPLE_STEP) {
            let frame = case.render(&mut mask, &mut codec);
            let det = &mut detectors
                .iter_mut()
                .find(|(l, _)| *l == case.light)
                .expect("every light")
                .1;
            let d = det.detect(&frame).expect("detects");
            let s = score_frame(d.blobs.blobs.first(), &mask);
            if s.detected != s.correct || (s.findable && !s.correct) {
                misses.push((case.index, case.placed, s));
            }
            tally.add(&s);
        }
        let msg = format!("seed {SEED}, {tally:?}, misses {misses:?}");
        assert_eq!(tally.frames, 30, "{msg}");
        assert!(tally.findable >= 15, "{msg}");
        assert!(tally.precision() >= PRECISION_FLOOR, "{msg}");
        assert!(tally.recall() >= RECALL_FLOOR, "{msg}");
        let err = tally.median_centroid_err_px().expect("some correct");
        assert!(err <= 1.5, "median centroid error {err} px; {msg}");
    }

    // The sample measures 1.0 and 1.0 (25 of 25 found) since a drifted
    // patch is judged by the scene; the full set 0.998 and 0.959.
    const PRECISION_FLOOR: f64 = 0.95;
    const RECALL_FLOOR: f64 = 0.9;
}
