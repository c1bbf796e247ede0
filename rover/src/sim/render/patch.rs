//! The sample patch (thesis 3.1): a piece of the parachute's fabric on a
//! rigid mount just in front of the lens, so it always fills the same
//! rectangle in the lower-right corner of the image. It is lit by the same
//! sun as the parachute but through its own fixed normal (facing back at
//! the camera and tilted up), which is exactly why a low sun or a shadow
//! makes it look different from the parachute on the ground (thesis 4.2).

use super::geometry::{PixelRect, Pose};
use super::lighting::{Light, Rgb};
use super::parachute::FABRIC;

/// How far the patch's normal is tilted up from pointing straight back at
/// the lens: the mount holds it nearly upright, unlike the canopy lying on
/// the ground, so a low sun lights the two very differently.
const NORMAL_TILT_DEG: f64 = 20.0;
/// The patch sees this much of the sky (the rover body hides the rest).
const SKY_VIEW: f32 = 0.7;

#[derive(Debug, Clone, Copy)]
pub struct Patch {
    pub rect: PixelRect,
    colour: Rgb,
}

impl Patch {
    pub fn new(rect: PixelRect, pose: &Pose, light: &Light, shadowed: bool) -> Self {
        let (s, c) = NORMAL_TILT_DEG.to_radians().sin_cos();
        let n = [
            (-pose.heading_h[0] * c) as f32,
            (-pose.heading_h[1] * c) as f32,
            s as f32,
        ];
        Self {
            rect,
            colour: light.shade(FABRIC, n, SKY_VIEW, !shadowed),
        }
    }

    /// The patch's colour at row `y`: the fabric sags a little on its mount,
    /// so it is a touch brighter at the top than at the bottom.
    #[inline]
    pub fn colour(&self, y: u32) -> Rgb {
        let h = (self.rect.y1 - self.rect.y0).max(1) as f32;
        let k = 1.02 - 0.04 * (y - self.rect.y0) as f32 / h;
        self.colour.map(|c| c * k)
    }
}
