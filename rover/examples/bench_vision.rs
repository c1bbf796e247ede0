//! Vision benchmark, judged against the truth: our detector and, with
//! `--features opencv`, OpenCV's usual colour-blob pipeline (cvtColor to
//! HSV, inRange with a box derived from the patch's HSV statistics,
//! morphologyEx open 3x3, connectedComponentsWithStats) on the same frames
//! of the vision benchmark set (`rover::sim::vision_set`): 500 frames with
//! the parachute 2-60 m away, off-centre and partly out of view, in three
//! lights, with the hills' distractor, the arm in view, 2-10 counts of
//! sensor noise and half of them JPEG-compressed at the camera stream's
//! quality, plus 100 frames with distractors only. Both pipelines are tuned
//! from the same sample patch (calibrated once per light) and see the same
//! frames; the renderer's truth mask scores the largest blob of each
//! (correct when its centroid lies on the parachute).
//!
//! One JSON object per line on stdout, per group of frames (`all`, each
//! light, each distance band, `edge`, `jpeg`, `no_parachute`): `frames`,
//! `ours_ms`, `peer_ms`, `ratio` (median time per frame; each frame is
//! timed `REPS` times by both and the median kept), and per pipeline
//! `precision`, `recall`, `centroid_err_px` (median over correct
//! detections), `area_err_pct`, plus `agree` (share of the timed frames on
//! which the two largest blobs agree: both none, or centroids within 1 px
//! and areas within 2 %). The `all` line carries the goals.
//!
//! `cargo run --release -p rover --example bench_vision [--features opencv]`

use rover::devices::{Blob, Frame};
use rover::sim::vision_set::{score_frame, vision_set, DayLight, FrameScore, Tally, VisionCase};
use rover::sim::{render_scene, TruthMask};
use rover::vision::{sample_patch, Detector, VisionConfig};
use std::collections::BTreeMap;
use std::time::Instant;

/// Seed of the set; the same seed gives the same 600 frames.
const SEED: u64 = 17;
const WITH_PARACHUTE: usize = 500;
const WITHOUT: usize = 100;
/// Timed runs per frame and pipeline (the median is kept).
const REPS: usize = 5;

/// Compresses and decodes a frame, as the camera stream does.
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
    Frame::from_rgb(frame.width(), frame.height(), img.into_raw(), frame.index).expect("same size")
}

/// Our detector's configuration in `light`, calibrated from its sample patch.
fn calibrated(light: DayLight) -> VisionConfig {
    let mut config = VisionConfig {
        ignore_above_row: Some(95),
        ..VisionConfig::default()
    };
    let (clean, _) = render_scene(&light.calibration_scene(), 0, 1);
    config.reference = Some(sample_patch(&clean, &config));
    config
}

fn median(mut t: Vec<f64>) -> f64 {
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// Median of `REPS` timed runs of `f`, in ms, and its last result.
fn timed<T>(mut f: impl FnMut() -> T) -> (f64, T) {
    let mut times = Vec::with_capacity(REPS);
    let mut last = None;
    for _ in 0..REPS {
        let t = Instant::now();
        let r = f();
        times.push(t.elapsed().as_secs_f64() * 1e3);
        last = Some(std::hint::black_box(r));
    }
    (median(times), last.expect("REPS > 0"))
}

/// Same largest blob: both none, or centroids within 1 px and areas within 2 %.
#[cfg_attr(not(feature = "opencv"), allow(dead_code))]
fn agree(a: Option<&Blob>, b: Option<&Blob>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(p), Some(q)) => {
            (p.centroid_x - q.centroid_x).abs() <= 1.0
                && (p.centroid_y - q.centroid_y).abs() <= 1.0
                && (f64::from(p.area) - f64::from(q.area)).abs()
                    <= 0.02 * f64::from(p.area.max(q.area))
        }
        _ => false,
    }
}

/// What one group of frames adds up to.
#[derive(Default)]
struct Group {
    ours: Tally,
    ours_ms: Vec<f64>,
    peer: Tally,
    peer_ms: Vec<f64>,
    agree: usize,
}

/// The groups a frame belongs to.
fn groups(case: &VisionCase) -> Vec<String> {
    let mut g = vec!["all".to_string(), case.light.name().to_string()];
    match case.placed {
        None => g.push("no_parachute".into()),
        Some((d, right)) => {
            g.push(
                match d {
                    d if d < 10.0 => "2-10m",
                    d if d < 30.0 => "10-30m",
                    _ => "30-60m",
                }
                .into(),
            );
            if right.abs() > 0.9 * case.scene.camera.hfov_deg / 2.0 {
                g.push("edge".into());
            }
        }
    }
    if case.jpeg {
        g.push("jpeg".into());
    }
    g
}

fn tally_json(t: &Tally) -> serde_json::Value {
    serde_json::json!({
        "precision": round(t.precision()),
        "recall": round(t.recall()),
        "centroid_err_px": t.median_centroid_err_px().map(round),
        "area_err_pct": t.median_area_err_pct().map(round),
        "detections": t.detections,
        "correct": t.correct,
        "findable": t.findable,
    })
}

fn main() {
    let cases = vision_set(SEED, WITH_PARACHUTE, WITHOUT);
    let mut detectors: BTreeMap<DayLight, Detector> = DayLight::ALL
        .iter()
        .map(|&l| (l, Detector::new(calibrated(l)).expect("config")))
        .collect();
    #[cfg(feature = "opencv")]
    let mut peers: BTreeMap<DayLight, opencv_peer::Peer> = DayLight::ALL
        .iter()
        .map(|&l| {
            (
                l,
                opencv_peer::Peer::new(&calibrated(l)).expect("opencv setup"),
            )
        })
        .collect();
    let mut out: BTreeMap<String, Group> = BTreeMap::new();
    let mut mask = TruthMask::default();
    let mut codec = jpeg_round_trip;
    for case in &cases {
        let frame = case.render(&mut mask, &mut codec);
        let det = detectors.get_mut(&case.light).expect("every light");
        let (ours_ms, d) = timed(|| det.detect(&frame).expect("detect"));
        let ours_best = d.blobs.blobs.first().copied();
        let ours: FrameScore = score_frame(ours_best.as_ref(), &mask);
        #[cfg(feature = "opencv")]
        let (peer_ms, peer, agreed) = {
            let mat = opencv_peer::to_mat(&frame).expect("mat");
            let p = peers.get_mut(&case.light).expect("every light");
            let (ms, blobs) = timed(|| p.detect(&mat).expect("opencv"));
            let best = blobs.first().copied();
            (
                Some(ms),
                Some(score_frame(best.as_ref(), &mask)),
                agree(ours_best.as_ref(), best.as_ref()),
            )
        };
        #[cfg(not(feature = "opencv"))]
        let (peer_ms, peer, agreed): (Option<f64>, Option<FrameScore>, bool) = (None, None, false);
        for name in groups(case) {
            let g = out.entry(name).or_default();
            g.ours.add(&ours);
            g.ours_ms.push(ours_ms);
            if let (Some(ms), Some(p)) = (peer_ms, peer.as_ref()) {
                g.peer.add(p);
                g.peer_ms.push(ms);
                g.agree += usize::from(agreed);
            }
        }
    }
    let order = [
        "all",
        "morning",
        "noon",
        "late_afternoon",
        "2-10m",
        "10-30m",
        "30-60m",
        "edge",
        "jpeg",
        "no_parachute",
    ];
    for name in order {
        let Some(g) = out.remove(name) else { continue };
        let ours_ms = median(g.ours_ms.clone());
        let mut line = serde_json::json!({
            "frames": name,
            "count": g.ours.frames,
            "seed": SEED,
            "reps": REPS,
            "ours_ms": round(ours_ms),
            "ours": tally_json(&g.ours),
        });
        if !g.peer_ms.is_empty() {
            let peer_ms = median(g.peer_ms.clone());
            line["peer_ms"] = round(peer_ms).into();
            line["ratio"] = round(ours_ms / peer_ms).into();
            line["opencv"] = tally_json(&g.peer);
            line["agree"] = round(g.agree as f64 / g.peer.frames as f64).into();
            #[cfg(feature = "opencv")]
            {
                line["opencv_threads"] = opencv::core::get_num_threads().unwrap_or(0).into();
            }
        }
        if name == "all" {
            line["goal"] = serde_json::json!(
                "ours precision and recall >= opencv's, centroid_err_px <= 1, ratio <= 0.25"
            );
        }
        println!("{line}");
    }
}

fn round(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

/// OpenCV's version of the same job, set up the way an OpenCV user would:
/// HSV thresholds around the patch's HSV mean (`mean ± max(k·σ, min)` per
/// channel, V only bounded below like our brightness band), the patch and
/// the rows above the horizon cleared from the mask, a 3x3 rectangular
/// opening, and `connectedComponentsWithStats` (8-connectivity).
#[cfg(feature = "opencv")]
mod opencv_peer {
    use opencv::core::{self, Mat, Scalar, Vector};
    use opencv::imgproc;
    use opencv::prelude::*;
    use rover::devices::{Blob, Frame};
    use rover::vision::VisionConfig;

    /// Minimum half-widths of the HSV box (OpenCV's 8-bit H is 0..180).
    const MIN_HALF: [f64; 3] = [5.0, 40.0, 0.0];
    const SIGMAS: f64 = 3.0;

    pub struct Peer {
        patch: core::Rect,
        top: i32,
        min_area: i32,
        max_area: i32,
        brightness_ratio: f64,
        kernel: Mat,
        hsv: Mat,
        mask: Mat,
        opened: Mat,
        labels: Mat,
        stats: Mat,
        centroids: Mat,
    }

    /// Copies a frame into an RGB Mat (done once per frame, outside timing:
    /// a camera driver would hand OpenCV a Mat directly).
    pub fn to_mat(frame: &Frame) -> opencv::Result<Mat> {
        let mut m = Mat::new_rows_cols_with_default(
            frame.height() as i32,
            frame.width() as i32,
            core::CV_8UC3,
            Scalar::all(0.0),
        )?;
        m.data_bytes_mut()?.copy_from_slice(frame.pixels());
        Ok(m)
    }

    impl Peer {
        pub fn new(cfg: &VisionConfig) -> opencv::Result<Self> {
            let p = cfg.patch;
            Ok(Self {
                patch: core::Rect::new(p.x as i32, p.y as i32, p.width as i32, p.height as i32),
                top: cfg.ignore_above_row.unwrap_or(0) as i32,
                min_area: cfg.min_area as i32,
                max_area: cfg.max_area.min(i32::MAX as u32) as i32,
                brightness_ratio: cfg.max_brightness_ratio,
                kernel: imgproc::get_structuring_element_def(
                    imgproc::MORPH_RECT,
                    core::Size::new(3, 3),
                )?,
                hsv: Mat::default(),
                mask: Mat::default(),
                opened: Mat::default(),
                labels: Mat::default(),
                stats: Mat::default(),
                centroids: Mat::default(),
            })
        }

        /// The whole pipeline on one RGB Mat; blobs largest first.
        pub fn detect(&mut self, rgb: &Mat) -> opencv::Result<Vec<Blob>> {
            imgproc::cvt_color_def(rgb, &mut self.hsv, imgproc::COLOR_RGB2HSV)?;
            let (mut mean, mut std) = (Vector::<f64>::new(), Vector::<f64>::new());
            {
                let roi = Mat::roi(&self.hsv, self.patch)?;
                core::mean_std_dev_def(&roi, &mut mean, &mut std)?;
            }
            let half =
                |c: usize| -> opencv::Result<f64> { Ok((SIGMAS * std.get(c)?).max(MIN_HALF[c])) };
            let (h, s, v) = (mean.get(0)?, mean.get(1)?, mean.get(2)?);
            let lower = Scalar::new(h - half(0)?, s - half(1)?, v / self.brightness_ratio, 0.0);
            let upper = Scalar::new(h + half(0)?, s + half(1)?, 255.0, 0.0);
            core::in_range(&self.hsv, &lower, &upper, &mut self.mask)?;
            Mat::roi_mut(&mut self.mask, self.patch)?.set_to_def(&Scalar::all(0.0))?;
            if self.top > 0 {
                let cols = self.mask.cols();
                let band = core::Rect::new(0, 0, cols, self.top);
                Mat::roi_mut(&mut self.mask, band)?.set_to_def(&Scalar::all(0.0))?;
            }
            imgproc::morphology_ex_def(
                &self.mask,
                &mut self.opened,
                imgproc::MORPH_OPEN,
                &self.kernel,
            )?;
            let n = imgproc::connected_components_with_stats_def(
                &self.opened,
                &mut self.labels,
                &mut self.stats,
                &mut self.centroids,
            )?;
            let mut blobs = Vec::new();
            for i in 1..n {
                let area = *self.stats.at_2d::<i32>(i, imgproc::CC_STAT_AREA)?;
                if area < self.min_area || area > self.max_area {
                    continue;
                }
                let left = *self.stats.at_2d::<i32>(i, imgproc::CC_STAT_LEFT)?;
                let top = *self.stats.at_2d::<i32>(i, imgproc::CC_STAT_TOP)?;
                let w = *self.stats.at_2d::<i32>(i, imgproc::CC_STAT_WIDTH)?;
                let hh = *self.stats.at_2d::<i32>(i, imgproc::CC_STAT_HEIGHT)?;
                blobs.push(Blob {
                    centroid_x: *self.centroids.at_2d::<f64>(i, 0)?,
                    centroid_y: *self.centroids.at_2d::<f64>(i, 1)?,
                    area: area as u32,
                    left: left as u32,
                    top: top as u32,
                    right: (left + w - 1) as u32,
                    bottom: (top + hh - 1) as u32,
                    // Not measured: the usual OpenCV pipeline stops at stats.
                    color: 0,
                });
            }
            blobs.sort_by_key(|b| std::cmp::Reverse(b.area));
            Ok(blobs)
        }
    }
}
