//! The pickup arm when the wind has pushed it into the camera's view
//! (thesis 4.2): a grey bar entering from the top (or bottom) edge with the
//! gripper's wider block at its end, close to the lens, drawn over
//! everything behind it.

use super::geometry::{PixelRect, Pose};
use super::lighting::{Light, Rgb};
use crate::sim::scenario::ImageEdge;

const ALBEDO: Rgb = [0.50, 0.50, 0.52];

#[derive(Debug, Clone, Copy)]
pub struct ArmOverlay {
    pub bar: PixelRect,
    pub gripper: PixelRect,
    colour: Rgb,
}

impl ArmOverlay {
    pub fn new(width: usize, height: usize, edge: ImageEdge, pose: &Pose, light: &Light) -> Self {
        let (w, h) = (width as f64, height as f64);
        let px = |f: f64, total: f64| (f * total).round() as u32;
        let (bar_rows, grip_rows) = match edge {
            ImageEdge::Top => ((0.0, 0.42), (0.42, 0.50)),
            ImageEdge::Bottom => ((0.58, 1.0), (0.50, 0.58)),
        };
        let bar = PixelRect {
            x0: px(0.42, w),
            x1: px(0.50, w),
            y0: px(bar_rows.0, h),
            y1: px(bar_rows.1, h),
        };
        let gripper = PixelRect {
            x0: px(0.38, w),
            x1: px(0.54, w),
            y0: px(grip_rows.0, h),
            y1: px(grip_rows.1, h),
        };
        // Its faces look back at the camera, tilted up like the patch's.
        let n = [
            (-pose.heading_h[0] * 0.7) as f32,
            (-pose.heading_h[1] * 0.7) as f32,
            0.71,
        ];
        Self {
            bar,
            gripper,
            colour: light.shade(ALBEDO, n, 0.6, true),
        }
    }

    /// The arm's colour at (x, y), or `None` where it is not.
    #[inline]
    pub fn at(&self, x: u32, y: u32) -> Option<Rgb> {
        let r = if self.bar.contains(x, y) {
            &self.bar
        } else if self.gripper.contains(x, y) {
            &self.gripper
        } else {
            return None;
        };
        // Rounded tube: darker towards its edges.
        let w = (r.x1 - r.x0).max(1) as f32;
        let across = ((x - r.x0) as f32 + 0.5) / w * 2.0 - 1.0;
        let k = 1.0 - 0.35 * across * across;
        Some(self.colour.map(|c| c * k))
    }

    /// The rectangle covering both parts.
    pub fn bounds(&self) -> PixelRect {
        PixelRect {
            x0: self.bar.x0.min(self.gripper.x0),
            y0: self.bar.y0.min(self.gripper.y0),
            x1: self.bar.x1.max(self.gripper.x1),
            y1: self.bar.y1.max(self.gripper.y1),
        }
    }
}
