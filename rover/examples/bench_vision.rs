//! Vision benchmark: our detector on 640x480 frames from the simulated
//! camera (morning, noon, late afternoon, a noisy sensor), and
//! with `--features opencv` OpenCV's usual colour-blob pipeline on the same
//! frames in the same run (cvtColor to HSV, inRange with a box derived from
//! the patch's HSV statistics, morphologyEx open 3x3,
//! connectedComponentsWithStats). One JSON object per line on stdout:
//! `frames, ours_ms, ours_min_ms, blobs` and, with OpenCV, `opencv_ms,
//! opencv_min_ms, ratio (ours/opencv), same_blobs`. Times are medians (and
//! minima) over repetitions, per frame.
//!
//! `cargo run --release -p rover --example bench_vision [--features opencv]`

use rover::devices::{Blob, Frame};
use rover::sim::{render_scene, LightingParams, SceneSetup};
use rover::vision::{sample_patch, Detector, VisionConfig};
use std::time::Instant;

const W: u32 = 640;
const H: u32 = 480;
const REPS: usize = 200;

/// One frame set: the simulated camera's view of the parachute ~6 m ahead
/// in one light.
struct Light {
    name: &'static str,
    sun_elevation_deg: f64,
    sun_azimuth_deg: f64,
    noise_sigma: f64,
}

impl Light {
    fn scene(&self, distance: f64, right_deg: f64) -> SceneSetup {
        let mut s = SceneSetup {
            lighting: LightingParams {
                sun_elevation_deg: self.sun_elevation_deg,
                sun_azimuth_deg: self.sun_azimuth_deg,
            },
            ..SceneSetup::default()
        };
        s.camera.noise_sigma = self.noise_sigma;
        s.with_cansat_at(distance, right_deg.to_radians())
    }
}

fn median_min(mut t: Vec<f64>) -> (f64, f64) {
    t.sort_by(f64::total_cmp);
    (t[t.len() / 2], t[0])
}

/// Same blobs: same count, centroids within 1 px, areas within 2%.
#[cfg_attr(not(feature = "opencv"), allow(dead_code))]
fn same_blobs(a: &[Blob], b: &[Blob]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(p, q)| {
            (p.centroid_x - q.centroid_x).abs() <= 1.0
                && (p.centroid_y - q.centroid_y).abs() <= 1.0
                && (f64::from(p.area) - f64::from(q.area)).abs()
                    <= 0.02 * f64::from(p.area.max(q.area))
        })
}

fn main() {
    let sets = [
        Light {
            name: "morning",
            sun_elevation_deg: 12.0,
            sun_azimuth_deg: 80.0,
            noise_sigma: 3.0,
        },
        Light {
            name: "noon",
            sun_elevation_deg: 72.0,
            sun_azimuth_deg: 180.0,
            noise_sigma: 3.0,
        },
        Light {
            name: "late_afternoon",
            sun_elevation_deg: 12.0,
            sun_azimuth_deg: 280.0,
            noise_sigma: 3.0,
        },
        Light {
            name: "noisy",
            sun_elevation_deg: 40.0,
            sun_azimuth_deg: 140.0,
            noise_sigma: 10.0,
        },
    ];
    for light in &sets {
        // Calibrated in this light, as the team does before a run.
        let mut config = VisionConfig {
            ignore_above_row: Some(95),
            ..VisionConfig::default()
        };
        let (clean, _) = render_scene(&light.scene(6.0, 0.0), 0, 1);
        config.reference = Some(sample_patch(&clean, &config));
        #[cfg(feature = "opencv")]
        let mut peer = opencv_peer::Peer::new(&config).expect("opencv setup");
        // A few frames per set: the parachute at different places, new noise each.
        let frames: Vec<Frame> = [(5.0, -8.0), (6.0, 0.0), (7.0, 6.0), (8.0, 12.0)]
            .iter()
            .enumerate()
            .map(|(i, &(d, right))| render_scene(&light.scene(d, right), i as u64 + 1, 1).0)
            .collect();
        let mut det = Detector::new(config.clone()).expect("config");
        let ours = det.detect(&frames[0]).expect("detect");
        let mut times = Vec::with_capacity(REPS);
        for i in 0..REPS {
            let t0 = Instant::now();
            let d = det.detect(&frames[i % frames.len()]).expect("detect");
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            std::hint::black_box(d);
        }
        let (ours_ms, ours_min_ms) = median_min(times);
        #[cfg_attr(not(feature = "opencv"), allow(unused_mut))]
        let mut line = serde_json::json!({
            "frames": light.name,
            "width": W,
            "height": H,
            "reps": REPS,
            "ours_ms": round(ours_ms),
            "ours_min_ms": round(ours_min_ms),
            "blobs": ours.blobs.blobs.len(),
            "fallback": ours.fallback,
        });
        #[cfg(feature = "opencv")]
        {
            let mats: Vec<opencv::core::Mat> = frames
                .iter()
                .map(|f| opencv_peer::to_mat(f).expect("mat"))
                .collect();
            let theirs = peer.detect(&mats[0]).expect("opencv");
            let mut times = Vec::with_capacity(REPS);
            for i in 0..REPS {
                let t0 = Instant::now();
                let b = peer.detect(&mats[i % mats.len()]).expect("opencv");
                times.push(t0.elapsed().as_secs_f64() * 1e3);
                std::hint::black_box(b);
            }
            let (opencv_ms, opencv_min_ms) = median_min(times);
            line["opencv_ms"] = round(opencv_ms).into();
            line["opencv_min_ms"] = round(opencv_min_ms).into();
            line["ratio"] = round(ours_ms / opencv_ms).into();
            line["opencv_blobs"] = theirs.len().into();
            line["same_blobs"] = same_blobs(&ours.blobs.blobs, &theirs).into();
            // The largest blob of each, to show how far apart they are.
            let first = |b: Option<&Blob>| {
                b.map(|b| serde_json::json!([round(b.centroid_x), round(b.centroid_y), b.area]))
            };
            line["ours_first"] = first(ours.blobs.blobs.first()).into();
            line["opencv_first"] = first(theirs.first()).into();
            line["opencv_threads"] = opencv::core::get_num_threads().unwrap_or(0).into();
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
