//! The simulated camera's renderer: what a camera 0.9 m above the playa
//! sees, drawn per pixel in linear RGB and then gamma-encoded to RGB8 —
//! ground, sky, hills, the landed parachute with its CanSat, the sample
//! patch in the lower-right corner, and optionally the failure cases of
//! thesis 4.2 (a shadow on the patch, an orange-ish blob on the hills, the
//! arm pushed into view by the wind).
//!
//! The renderer is world-independent: a [`SceneSetup`] says where
//! everything is and [`render_scene`] (or a reusable [`Renderer`]) returns
//! the frame and its [`RenderTruth`], the pixels that really are the
//! parachute. Geometry is documented in `geometry.rs`; in short, pixel
//! (x, y) looks along `fwd + (x - cx)/f * right - (y - cy)/f * up` and the
//! horizon is the row `cy - f tan(tilt)`.
//!
//! Speed: per-row ground distances and per-column ray offsets are
//! precomputed; the parachute, its shadow, the hills' blob, the patch and the
//! arm are only evaluated inside their boxes; sensor noise is one hash per
//! pixel of (seed, frame index, pixel), never a random stream.

mod arm;
mod geometry;
mod ground;
mod hills;
mod lighting;
mod noise;
mod parachute;
mod patch;
mod sky;
#[cfg(test)]
mod tests;

pub use geometry::PixelRect;
pub use parachute::{CANOPY_HEIGHT_M, CANOPY_RADIUS_M};

use crate::devices::Frame;
use crate::geo::{bearing_deg_to_heading, heading_to_bearing_deg, Point};
use crate::sim::scenario::{ArmInView, CameraOptions, CameraParams, LightingParams};
use geometry::{CameraGeometry, Pose};
use ground::{GroundRow, GroundTexture};
use hills::Hills;
use lighting::{Light, Rgb};
use parachute::{Heap, Hit};
use patch::Patch;
use serde::Serialize;

/// Everything a frame depends on besides its index and the seed.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneSetup {
    pub camera: CameraParams,
    pub lighting: LightingParams,
    pub options: CameraOptions,
    /// The rover (and camera) position, mission frame.
    pub rover: Point,
    /// Radians, 0 = East, counter-clockwise (the internal convention).
    pub heading: f64,
    /// The landed CanSat; the canopy lies `options.chute_offset_m` from it.
    /// `None`: nothing on the ground (still falling, or carried).
    pub cansat: Option<Point>,
    /// Wind speed at the rover, m/s (for `arm_in_view = "wind"`).
    pub wind_mps: f64,
}

impl Default for SceneSetup {
    fn default() -> Self {
        Self {
            camera: CameraParams::default(),
            lighting: LightingParams::default(),
            options: CameraOptions::default(),
            rover: Point::default(),
            heading: 0.0,
            cansat: None,
            wind_mps: 0.0,
        }
    }
}

impl SceneSetup {
    /// Puts the CanSat `distance_m` from the rover, `right_rad` to the right
    /// of its heading (negative: to the left).
    pub fn with_cansat_at(mut self, distance_m: f64, right_rad: f64) -> Self {
        self.cansat = Some(self.rover.offset(self.heading - right_rad, distance_m));
        self
    }

    /// The centre of the canopy heap on the ground.
    pub fn canopy_centre(&self) -> Option<Point> {
        let o = &self.options;
        self.cansat.map(|c| {
            c.offset(
                bearing_deg_to_heading(o.chute_offset_bearing_deg),
                o.chute_offset_m,
            )
        })
    }

    /// Whether the arm hangs in view in this scene.
    pub fn arm_in_view(&self) -> bool {
        match self.options.arm_in_view {
            ArmInView::Always => true,
            ArmInView::Never => false,
            ArmInView::Wind => self.wind_mps >= self.options.arm_wind_threshold_mps,
        }
    }
}

/// What a rendered frame really shows, for tests and scoring: the
/// parachute's pixels (the canopy heap only: not the patch, not the hill
/// blob, not the CanSat, and not where the arm or the patch covers it).
/// Pixel coordinates are column/row indices; a centroid is their mean.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RenderTruth {
    pub frame_index: u64,
    pub parachute_area_px: u32,
    pub parachute_centroid: Option<(f64, f64)>,
    /// Half-open box around the parachute's pixels.
    pub parachute_bbox: Option<PixelRect>,
    /// Fractional row of the horizon: `cy - f tan(tilt)`.
    pub horizon_row: f64,
    pub patch_rect: PixelRect,
    pub patch_shadowed: bool,
    pub cansat_area_px: u32,
    /// Box around the hill blob, when it is in view (above the horizon
    /// unless `hill_blob_raise_deg` is negative).
    pub hill_blob_rect: Option<PixelRect>,
    /// Box around the arm, when it is in view.
    pub arm_rect: Option<PixelRect>,
}

/// The parachute's pixels as a bitmap: exactly the pixels [`RenderTruth`]
/// counts in `parachute_area_px`, so a detector can be scored against the
/// truth ("is this centroid on the parachute?"), not against another
/// detector.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct TruthMask {
    width: u32,
    height: u32,
    /// One bit per pixel, row-major, 64 pixels per word.
    bits: Vec<u64>,
}

impl TruthMask {
    /// An empty mask of `width × height` pixels.
    pub fn new(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            bits: vec![0; n.div_ceil(64)],
        }
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// Whether pixel (x, y) shows the parachute; false outside the frame.
    pub fn get(&self, x: u32, y: u32) -> bool {
        if x >= self.width || y >= self.height {
            return false;
        }
        let i = y as usize * self.width as usize + x as usize;
        self.bits[i / 64] >> (i % 64) & 1 == 1
    }

    /// Whether the pixel containing the point (x, y) (pixel centres at
    /// integer coordinates, as centroids are) shows the parachute.
    pub fn contains_point(&self, x: f64, y: f64) -> bool {
        let (px, py) = (x.round(), y.round());
        px >= 0.0 && py >= 0.0 && self.get(px as u32, py as u32)
    }

    /// Number of parachute pixels.
    pub fn count(&self) -> u32 {
        self.bits.iter().map(|w| w.count_ones()).sum()
    }

    fn set(&mut self, x: u32, y: u32) {
        let i = y as usize * self.width as usize + x as usize;
        self.bits[i / 64] |= 1 << (i % 64);
    }

    fn reset(&mut self, width: u32, height: u32) {
        if (self.width, self.height) != (width, height) {
            *self = Self::new(width, height);
        } else {
            self.bits.fill(0);
        }
    }
}

/// A renderer for one camera: the precomputed geometry and the run's
/// ground texture, reused across frames.
#[derive(Debug, Clone)]
pub struct Renderer {
    camera: CameraParams,
    geometry: CameraGeometry,
    texture: GroundTexture,
    seed: u64,
    /// Linear [0, 1] in 4096 steps -> gamma-encoded 0..255.
    gamma: Box<[u8; GAMMA_STEPS]>,
    /// value + NOISE_HEADROOM -> value clamped to 0..=255.
    saturate: Box<[u8; SATURATE_LEN]>,
}

const GAMMA_STEPS: usize = 4096;
/// Noise never exceeds 128 * 64 / 73.9 < 111 counts (sigma is at most 64).
const NOISE_HEADROOM: i32 = 128;
const SATURATE_LEN: usize = 512;

impl Renderer {
    pub fn new(camera: &CameraParams, seed: u64) -> Self {
        let gamma = Box::new(std::array::from_fn(|i| {
            (255.0 * (i as f32 / (GAMMA_STEPS - 1) as f32).powf(1.0 / 2.2)).round() as u8
        }));
        let saturate = Box::new(std::array::from_fn(|i| {
            (i as i32 - NOISE_HEADROOM).clamp(0, 255) as u8
        }));
        Self {
            camera: *camera,
            saturate,
            geometry: CameraGeometry::new(camera),
            texture: GroundTexture::new(seed),
            seed,
            gamma,
        }
    }

    pub fn horizon_row(&self) -> f64 {
        self.geometry.horizon_row()
    }

    /// Renders frame `frame_index` of `scene`. The noise depends on the
    /// seed and the index only; a scene with another camera rebuilds the
    /// precomputed geometry first.
    pub fn render(&mut self, scene: &SceneSetup, frame_index: u64) -> (Frame, RenderTruth) {
        self.render_inner(scene, frame_index, None)
    }

    /// [`Renderer::render`], also filling `mask` with the parachute's
    /// pixels (resized to the frame if needed).
    pub fn render_with_mask(
        &mut self,
        scene: &SceneSetup,
        frame_index: u64,
        mask: &mut TruthMask,
    ) -> (Frame, RenderTruth) {
        self.render_inner(scene, frame_index, Some(mask))
    }

    fn render_inner(
        &mut self,
        scene: &SceneSetup,
        frame_index: u64,
        mut mask: Option<&mut TruthMask>,
    ) -> (Frame, RenderTruth) {
        if scene.camera != self.camera {
            self.camera = scene.camera;
            self.geometry = CameraGeometry::new(&scene.camera);
        }
        let g = &self.geometry;
        let (w, h) = (g.width, g.height);
        if let Some(m) = mask.as_deref_mut() {
            m.reset(w as u32, h as u32);
        }
        let cam = &self.camera;
        let origin = Point::new(
            (scene.rover.x / ground::PERIOD_M).floor() * ground::PERIOD_M,
            (scene.rover.y / ground::PERIOD_M).floor() * ground::PERIOD_M,
        );
        let pose = Pose::new(g, scene.rover, scene.heading, origin);
        let light = Light::new(&scene.lighting, cam.exposure);
        let sky = sky::sky_rows(g, &light);
        let ground_rows: Vec<GroundRow> = g
            .row_forward
            .iter()
            .map(|&f| GroundRow::new(f, &light))
            .collect();
        let heading_bearing = heading_to_bearing_deg(scene.heading).to_radians();
        let blob_bearing = scene
            .options
            .hill_blob
            .then_some(scene.options.hill_blob_bearing_deg.to_radians());
        let hills = Hills::new(
            g,
            &light,
            heading_bearing,
            blob_bearing,
            scene.options.hill_blob_raise_deg.to_radians(),
        );
        let rel = |p: Point| [p.x - origin.x, p.y - origin.y];
        let heap = scene
            .cansat
            .zip(scene.canopy_centre())
            .and_then(|(can, centre)| Heap::new(g, &pose, &light, rel(centre), rel(can)));
        let [px0, py0, px1, py1] = cam.patch_rect;
        let patch_rect = PixelRect {
            x0: px0.min(w as u32),
            y0: py0.min(h as u32),
            x1: px1.min(w as u32),
            y1: py1.min(h as u32),
        };
        let patch = Patch::new(patch_rect, &pose, &light, scene.options.patch_shadow);
        let arm = scene
            .arm_in_view()
            .then(|| arm::ArmOverlay::new(w, h, scene.options.arm_edge, &pose, &light));
        let arm_bounds = arm.as_ref().map(|a| a.bounds()).unwrap_or_default();

        let key = noise::frame_key(self.seed, frame_index);
        let noise = noise::PixelNoise::new(key, cam.noise_sigma);
        let gamma = &self.gamma;
        let saturate = &self.saturate;
        let mut pixels = vec![0u8; w * h * 3];
        let mut acc = Accum::default();
        let mut cansat_area_px = 0u32;
        let [ex, ey, _] = pose.eye;
        let [hx, hy] = pose.heading_h;
        let (rx, ry) = (pose.right_h[0] as f32, pose.right_h[1] as f32);
        let covered = |x: u32, y: u32| {
            patch_rect.contains(x, y) || arm.as_ref().is_some_and(|a| a.at(x, y).is_some())
        };
        let mut lin: Vec<Rgb> = vec![[0.0; 3]; w];
        let mut tex_row = vec![1.0f32; w];

        for y in 0..h {
            let yu = y as u32;
            let v = g.row_v[y];
            let ground = g.row_s[y];
            let grow = &ground_rows[y];
            // The ground point of column x is base + lateral(x) * right.
            let (bx, by) = {
                let f = g.row_forward[y] as f64;
                ((ex + f * hx) as f32, (ey + f * hy) as f32)
            };
            let ground_at = |x: usize| {
                let lat = ground.unwrap_or(0.0) * g.col_u[x];
                (bx + lat * rx, by + lat * ry)
            };
            // 1. Ground, or hills and sky.
            match ground {
                Some(s) => {
                    ground::texture_row(
                        &self.texture,
                        grow,
                        (bx, by),
                        s,
                        &g.col_u,
                        (rx, ry),
                        &mut tex_row,
                    );
                    for (px, &t) in lin.iter_mut().zip(&tex_row) {
                        *px = ground::colour(grow, t, true);
                    }
                }
                None => {
                    for (x, px) in lin.iter_mut().enumerate() {
                        *px = if yu >= hills.top[x] {
                            hills.colour
                        } else {
                            sky[y]
                        };
                    }
                }
            }
            // The hill blob: on the sky side, or where a tilted camera (a
            // negative raise) puts it below the horizon row.
            if let Some(b) = hills.blob.as_ref().filter(|b| {
                yu >= b.rect.y0
                    && yu < b.rect.y1
                    && (ground.is_none() || scene.options.hill_blob_raise_deg < 0.0)
            }) {
                for x in b.rect.x0..b.rect.x1 {
                    if b.contains(x, yu) {
                        lin[x as usize] = b.colour;
                    }
                }
            }
            // 2. The heap's shadow, then the heap itself, inside their boxes.
            if let Some(hp) = heap.as_ref() {
                let sb = &hp.shadow_bbox;
                if ground.is_some() && yu >= sb.y0 && yu < sb.y1 {
                    for x in sb.x0 as usize..sb.x1 as usize {
                        let (gx, gy) = ground_at(x);
                        if hp.shadows(gx as f64, gy as f64) {
                            lin[x] = ground::colour(grow, tex_row[x], false);
                        }
                    }
                }
                let b = &hp.bbox;
                if yu >= b.y0 && yu < b.y1 {
                    let t_max = ground.map_or(f64::INFINITY, |s| s as f64 * 1.0001);
                    for x in b.x0..b.x1 {
                        let d = pose.ray(g.col_u[x as usize] as f64, v as f64);
                        match hp.trace(&light, pose.eye, d, t_max) {
                            Some(Hit::Canopy(k)) => {
                                lin[x as usize] = k;
                                if !covered(x, yu) {
                                    acc.add(x, yu);
                                    if let Some(m) = mask.as_deref_mut() {
                                        m.set(x, yu);
                                    }
                                }
                            }
                            Some(Hit::Can(k)) => {
                                lin[x as usize] = k;
                                if !covered(x, yu) {
                                    cansat_area_px += 1;
                                }
                            }
                            None => {}
                        }
                    }
                }
            }
            // 3. What is mounted in front of the lens covers everything.
            if yu >= patch_rect.y0 && yu < patch_rect.y1 {
                let c = patch.colour(yu);
                for px in &mut lin[patch_rect.x0 as usize..patch_rect.x1 as usize] {
                    *px = c;
                }
            }
            if let Some(a) = arm
                .as_ref()
                .filter(|_| yu >= arm_bounds.y0 && yu < arm_bounds.y1)
            {
                for x in arm_bounds.x0..arm_bounds.x1 {
                    if let Some(c) = a.at(x, yu) {
                        lin[x as usize] = c;
                    }
                }
            }
            // 4. Gamma, sensor noise, bytes; one hash per pair of pixels.
            let out = &mut pixels[y * w * 3..(y + 1) * w * 3];
            let first_pair = (y * w.div_ceil(2)) as u64;
            let encode = |c: f32, n: i32| -> u8 {
                let l = float_to_index(c.clamp(0.0, 1.0) * (GAMMA_STEPS - 1) as f32)
                    & (GAMMA_STEPS - 1);
                // The offset table clamps to 0..=255 without branches.
                saturate[((gamma[l] as i32 + n + NOISE_HEADROOM) as usize) & (SATURATE_LEN - 1)]
            };
            let mut pairs = out.chunks_exact_mut(6).zip(lin.chunks_exact(2));
            for (p, (o, c)) in (&mut pairs).enumerate() {
                let n = noise.pair(first_pair + p as u64);
                for j in 0..6 {
                    o[j] = encode(c[j / 3][j % 3], n[j]);
                }
            }
            if w % 2 == 1 {
                let n = noise.pair(first_pair + (w / 2) as u64);
                let c = lin[w - 1];
                for k in 0..3 {
                    out[(w - 1) * 3 + k] = encode(c[k], n[k]);
                }
            }
        }
        let frame = match Frame::from_rgb(w as u32, h as u32, pixels, frame_index) {
            Ok(f) => f,
            // The buffer is sized from the same w and h: cannot happen.
            Err(e) => unreachable!("{e}"),
        };
        let truth = RenderTruth {
            frame_index,
            parachute_area_px: acc.area,
            parachute_centroid: acc.centroid(),
            parachute_bbox: acc.bbox(),
            horizon_row: g.horizon_row(),
            patch_rect,
            patch_shadowed: scene.options.patch_shadow,
            cansat_area_px,
            hill_blob_rect: hills.blob.map(|b| b.rect),
            arm_rect: arm.map(|_| arm_bounds),
        };
        (frame, truth)
    }
}

/// Rounds a float in [0, 2^22) to the nearest integer by the mantissa
/// trick: adding 2^23 leaves the integer in the low mantissa bits. Much
/// cheaper than `as`, whose saturating semantics cost several instructions
/// in the innermost loops.
#[inline(always)]
pub(crate) fn float_to_index(v: f32) -> usize {
    ((v + 8_388_608.0).to_bits() & 0x7F_FFFF) as usize
}

/// Renders one frame of `setup` with noise from (`seed`, `frame_index`).
/// Builds a fresh renderer; reuse a [`Renderer`] for many frames.
pub fn render_scene(setup: &SceneSetup, frame_index: u64, seed: u64) -> (Frame, RenderTruth) {
    Renderer::new(&setup.camera, seed).render(setup, frame_index)
}

/// Running sums of the parachute's pixels.
#[derive(Debug, Default)]
struct Accum {
    area: u32,
    sum_x: f64,
    sum_y: f64,
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
}

impl Accum {
    #[inline]
    fn add(&mut self, x: u32, y: u32) {
        if self.area == 0 {
            (self.x0, self.y0, self.x1, self.y1) = (x, y, x + 1, y + 1);
        } else {
            self.x0 = self.x0.min(x);
            self.y0 = self.y0.min(y);
            self.x1 = self.x1.max(x + 1);
            self.y1 = self.y1.max(y + 1);
        }
        self.area += 1;
        self.sum_x += x as f64;
        self.sum_y += y as f64;
    }

    fn centroid(&self) -> Option<(f64, f64)> {
        (self.area > 0).then(|| (self.sum_x / self.area as f64, self.sum_y / self.area as f64))
    }

    fn bbox(&self) -> Option<PixelRect> {
        (self.area > 0).then_some(PixelRect {
            x0: self.x0,
            y0: self.y0,
            x1: self.x1,
            y1: self.y1,
        })
    }
}
