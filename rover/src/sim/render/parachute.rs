//! The landed parachute: its canopy collapsed into a low heap on the lake
//! bed, modelled as the upper half of an ellipsoid 1.2 m across and 0.3 m
//! tall (tall enough to be seen from a camera 0.9 m up), with the CanSat, a
//! small grey cylinder, beside or under it. Both are ray-traced only inside
//! their projected bounding box, and the heap's shadow on the ground is
//! traced only inside the box of where it can fall.

use super::geometry::{dot, CameraGeometry, PixelRect, Pose};
use super::lighting::{Light, Rgb};

/// The parachute fabric's albedo; the sample patch is the same fabric.
pub const FABRIC: Rgb = [0.78, 0.27, 0.045];
const CAN_ALBEDO: Rgb = [0.45, 0.45, 0.47];
pub const CANOPY_RADIUS_M: f64 = 0.6;
pub const CANOPY_HEIGHT_M: f64 = 0.3;
const CAN_RADIUS_M: f64 = 0.06;
const CAN_HEIGHT_M: f64 = 0.12;
/// Longest shadow drawn (a sun near the horizon casts one to infinity).
const MAX_SHADOW_M: f64 = 12.0;

/// What a ray hit first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Hit {
    Canopy(Rgb),
    Can(Rgb),
}

#[derive(Debug, Clone)]
pub struct Heap {
    /// Canopy centre and CanSat position on the ground, frame-relative.
    centre: [f64; 2],
    can: [f64; 2],
    /// Pixels the canopy or the CanSat may cover.
    pub bbox: PixelRect,
    /// Pixels where their shadow may fall.
    pub shadow_bbox: PixelRect,
    sun: [f64; 3],
}

impl Heap {
    /// `None` when nothing of it can be in view.
    pub fn new(
        g: &CameraGeometry,
        pose: &Pose,
        light: &Light,
        centre: [f64; 2],
        can: [f64; 2],
    ) -> Option<Heap> {
        let sun = light.sun_dir.map(|c| c as f64);
        let (a, c) = (CANOPY_RADIUS_M, CANOPY_HEIGHT_M);
        let mut pts = Vec::with_capacity(16);
        for (sx, sy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
            for z in [0.0, c] {
                pts.push([centre[0] + sx * a, centre[1] + sy * a, z]);
            }
            for z in [0.0, CAN_HEIGHT_M] {
                pts.push([can[0] + sx * CAN_RADIUS_M, can[1] + sy * CAN_RADIUS_M, z]);
            }
        }
        let bbox = screen_box(g, pose, &pts)?;
        let shadow_bbox = if light.casts_shadows() {
            let len = (c / (sun[2] / sun[0].hypot(sun[1]).max(1e-9))).min(MAX_SHADOW_M);
            let h = sun[0].hypot(sun[1]).max(1e-9);
            let off = [-sun[0] / h * len, -sun[1] / h * len];
            let mut pts = Vec::with_capacity(8);
            for (sx, sy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
                for o in [[0.0, 0.0], off] {
                    pts.push([centre[0] + o[0] + sx * a, centre[1] + o[1] + sy * a, 0.0]);
                }
            }
            screen_box(g, pose, &pts).unwrap_or_default()
        } else {
            PixelRect::default()
        };
        Some(Heap {
            centre,
            can,
            bbox,
            shadow_bbox,
            sun,
        })
    }

    /// Ray parameter of the first hit of `o + t d` on the canopy, if any,
    /// with the point above the ground.
    #[inline]
    fn canopy_t(&self, o: [f64; 3], d: [f64; 3]) -> Option<f64> {
        // Scale the ellipsoid to a unit sphere.
        let (ia, ic) = (1.0 / CANOPY_RADIUS_M, 1.0 / CANOPY_HEIGHT_M);
        let oc = [
            (o[0] - self.centre[0]) * ia,
            (o[1] - self.centre[1]) * ia,
            o[2] * ic,
        ];
        let ds = [d[0] * ia, d[1] * ia, d[2] * ic];
        let qa = dot(ds, ds);
        let qb = dot(oc, ds);
        let qc = dot(oc, oc) - 1.0;
        let disc = qb * qb - qa * qc;
        if disc <= 0.0 || qc < 0.0 {
            // A miss, or the camera inside the heap (the rover on top of it).
            return None;
        }
        let t = (-qb - disc.sqrt()) / qa;
        (t > 0.0 && o[2] + t * d[2] >= 0.0).then_some(t)
    }

    #[inline]
    fn can_t(&self, o: [f64; 3], d: [f64; 3]) -> Option<(f64, [f32; 3])> {
        let (px, py) = (o[0] - self.can[0], o[1] - self.can[1]);
        let mut best: Option<(f64, [f32; 3])> = None;
        // The side.
        let qa = d[0] * d[0] + d[1] * d[1];
        let qb = px * d[0] + py * d[1];
        let qc = px * px + py * py - CAN_RADIUS_M * CAN_RADIUS_M;
        let disc = qb * qb - qa * qc;
        if qa > 1e-12 && disc > 0.0 && qc > 0.0 {
            let t = (-qb - disc.sqrt()) / qa;
            let z = o[2] + t * d[2];
            if t > 0.0 && (0.0..=CAN_HEIGHT_M).contains(&z) {
                let n = [
                    (px + t * d[0]) / CAN_RADIUS_M,
                    (py + t * d[1]) / CAN_RADIUS_M,
                    0.0,
                ];
                best = Some((t, n.map(|c| c as f32)));
            }
        }
        // The top.
        if d[2] < 0.0 && o[2] > CAN_HEIGHT_M {
            let t = (CAN_HEIGHT_M - o[2]) / d[2];
            let (x, y) = (px + t * d[0], py + t * d[1]);
            if x * x + y * y <= CAN_RADIUS_M * CAN_RADIUS_M && best.is_none_or(|(b, _)| t < b) {
                best = Some((t, [0.0, 0.0, 1.0]));
            }
        }
        best
    }

    /// What the ray `o + t d` meets first, if it meets the heap before `t_max`.
    #[inline]
    pub fn trace(&self, light: &Light, o: [f64; 3], d: [f64; 3], t_max: f64) -> Option<Hit> {
        let canopy = self.canopy_t(o, d).filter(|&t| t < t_max);
        let can = self.can_t(o, d).filter(|&(t, _)| t < t_max);
        match (canopy, can) {
            (Some(tc), can) if can.is_none_or(|(tk, _)| tc <= tk) => {
                let p = [
                    o[0] + tc * d[0] - self.centre[0],
                    o[1] + tc * d[1] - self.centre[1],
                    o[2] + tc * d[2],
                ];
                let (ia2, ic2) = (CANOPY_RADIUS_M.powi(-2), CANOPY_HEIGHT_M.powi(-2));
                let n = [p[0] * ia2, p[1] * ia2, p[2] * ic2];
                let len = dot(n, n).sqrt();
                let n = n.map(|c| (c / len) as f32);
                // Gores and folds: the panels catch the light a little differently.
                let gore = 0.94 + 0.06 * (12.0 * p[1].atan2(p[0])).cos() as f32;
                let albedo = FABRIC.map(|c| c * gore);
                Some(Hit::Canopy(light.shade(albedo, n, 0.5 + 0.5 * n[2], true)))
            }
            (_, Some((_, n))) => Some(Hit::Can(light.shade(CAN_ALBEDO, n, 0.5 + 0.5 * n[2], true))),
            _ => None,
        }
    }

    /// Whether the ground point (x, y) lies in the heap's shadow.
    #[inline]
    pub fn shadows(&self, x: f64, y: f64) -> bool {
        let o = [x, y, 0.0];
        let (ia, ic) = (1.0 / CANOPY_RADIUS_M, 1.0 / CANOPY_HEIGHT_M);
        let oc = [(x - self.centre[0]) * ia, (y - self.centre[1]) * ia, 0.0];
        let ds = [self.sun[0] * ia, self.sun[1] * ia, self.sun[2] * ic];
        let qb = dot(oc, ds);
        let qc = dot(oc, oc) - 1.0;
        let disc = qb * qb - dot(ds, ds) * qc;
        // Under the canopy (qc < 0) is shadow too; otherwise the sunward
        // ray must meet it ahead.
        (disc > 0.0 && (qc < 0.0 || qb < 0.0)) || self.can_t(o, self.sun).is_some()
    }
}

/// The pixels covering the projections of `pts`; the whole frame when some
/// are behind the camera and some are not (the object is beside the lens).
fn screen_box(g: &CameraGeometry, pose: &Pose, pts: &[[f64; 3]]) -> Option<PixelRect> {
    let proj: Vec<_> = pts.iter().map(|&p| pose.project(g, p)).collect();
    if proj.iter().all(Option::is_none) {
        return None;
    }
    if proj.iter().any(Option::is_none) {
        return Some(PixelRect {
            x0: 0,
            y0: 0,
            x1: g.width as u32,
            y1: g.height as u32,
        });
    }
    let (mut x_min, mut y_min, mut x_max, mut y_max) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for (x, y, _) in proj.into_iter().flatten() {
        x_min = x_min.min(x);
        x_max = x_max.max(x);
        y_min = y_min.min(y);
        y_max = y_max.max(y);
    }
    let r = PixelRect::covering(
        x_min - 1.0,
        y_min - 1.0,
        x_max + 1.0,
        y_max + 1.0,
        g.width,
        g.height,
    );
    (!r.is_empty()).then_some(r)
}
