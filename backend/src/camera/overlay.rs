//! What the calibration page draws over a frame, done here so every client
//! gets the same picture from one encoding: the mask tinted cyan (the
//! parachute is orange, the playa beige: cyan stands out on both), a box
//! round each blob (green for the largest, the one cameraAttract steers
//! for; yellow for the rest), and the sample patch outlined white, or red
//! while it is rejected and the reference is used. The mask view is the
//! bare mask in white on black with the patch outlined in grey.

use rover::vision::{Mask, Rect, VisionView};

const TINT: [u8; 3] = [0, 255, 255];
const LARGEST: [u8; 3] = [0, 230, 0];
const OTHER: [u8; 3] = [255, 230, 0];
const PATCH_OK: [u8; 3] = [255, 255, 255];
const PATCH_REJECTED: [u8; 3] = [255, 0, 0];
/// Outline thickness, pixels.
const LINE: u32 = 2;

/// An RGB8 image being drawn on.
struct Canvas<'a, const N: usize> {
    px: &'a mut [u8],
    width: u32,
    height: u32,
}

impl<const N: usize> Canvas<'_, N> {
    fn put(&mut self, x: u32, y: u32, c: [u8; N]) {
        if x < self.width && y < self.height {
            let i = (y as usize * self.width as usize + x as usize) * N;
            self.px[i..i + N].copy_from_slice(&c);
        }
    }

    /// The outline of the inclusive box (left, top)..=(right, bottom),
    /// `LINE` pixels thick, inside the box.
    fn outline(&mut self, left: u32, top: u32, right: u32, bottom: u32, c: [u8; N]) {
        let right = right.min(self.width.saturating_sub(1));
        let bottom = bottom.min(self.height.saturating_sub(1));
        if left > right || top > bottom {
            return;
        }
        for k in 0..LINE {
            for x in left..=right {
                self.put(x, top.saturating_add(k).min(bottom), c);
                self.put(x, bottom.saturating_sub(k).max(top), c);
            }
            for y in top..=bottom {
                self.put(left.saturating_add(k).min(right), y, c);
                self.put(right.saturating_sub(k).max(left), y, c);
            }
        }
    }

    fn rect(&mut self, r: &Rect, c: [u8; N]) {
        if r.width == 0 || r.height == 0 {
            return;
        }
        let right = r.right().saturating_sub(1).min(u64::from(u32::MAX)) as u32;
        let bottom = r.bottom().saturating_sub(1).min(u64::from(u32::MAX)) as u32;
        self.outline(r.x, r.y, right, bottom, c);
    }
}

/// Calls `f(x, y)` for every set pixel of `mask`, word by word.
fn for_each_set(mask: &Mask, mut f: impl FnMut(u32, u32)) {
    for y in 0..mask.height() {
        for (w, &word) in mask.row(y).iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let b = bits.trailing_zeros();
                bits &= bits - 1;
                f(w as u32 * 64 + b, y);
            }
        }
    }
}

/// The frame with mask tint, blob boxes and the patch outline (RGB8).
pub fn overlay(view: &VisionView) -> Vec<u8> {
    let frame = &view.frame;
    let (width, height) = (frame.width(), frame.height());
    let mut px = frame.pixels().to_vec();
    if let Some(mask) = &view.detection.mask {
        if mask.width() == width && mask.height() == height {
            for_each_set(mask, |x, y| {
                let i = (y as usize * width as usize + x as usize) * 3;
                for c in 0..3 {
                    px[i + c] = ((u16::from(px[i + c]) + u16::from(TINT[c])) / 2) as u8;
                }
            });
        }
    }
    let mut canvas = Canvas::<3> {
        px: &mut px,
        width,
        height,
    };
    for (k, b) in view.detection.blobs.blobs.iter().enumerate().rev() {
        let colour = if k == 0 { LARGEST } else { OTHER };
        canvas.outline(b.left, b.top, b.right, b.bottom, colour);
    }
    let patch_colour = if view.detection.fallback {
        PATCH_REJECTED
    } else {
        PATCH_OK
    };
    canvas.rect(&view.patch, patch_colour);
    px
}

/// The mask alone: white where segmented, black elsewhere, the patch
/// outlined in grey (8-bit grey, one byte a pixel).
pub fn mask_image(view: &VisionView) -> Vec<u8> {
    let (width, height) = (view.frame.width(), view.frame.height());
    let mut px = vec![0u8; width as usize * height as usize];
    if let Some(mask) = &view.detection.mask {
        if mask.width() == width && mask.height() == height {
            for_each_set(mask, |x, y| {
                px[y as usize * width as usize + x as usize] = 255
            });
        }
    }
    let mut canvas = Canvas::<1> {
        px: &mut px,
        width,
        height,
    };
    canvas.rect(&view.patch, [128]);
    px
}

#[cfg(test)]
mod tests {
    use super::*;
    use rover::devices::{Blob, BlobFrame, Frame};
    use rover::vision::{sample_patch, Detection, VisionConfig};
    use std::sync::Arc;

    fn view(fallback: bool) -> VisionView {
        let frame = Frame::filled(64, 48, [100, 100, 100], 3);
        let cfg = VisionConfig {
            frame_width: 64,
            frame_height: 48,
            patch: Rect::new(50, 30, 10, 10),
            ..VisionConfig::default()
        };
        let mut mask = Mask::new(64, 48);
        for y in 10..20 {
            for x in 5..25 {
                mask.set(x, y, true);
            }
        }
        VisionView {
            stamp: 1.0,
            detection: Detection {
                blobs: BlobFrame {
                    width: 64,
                    height: 48,
                    blobs: vec![Blob {
                        centroid_x: 14.5,
                        centroid_y: 14.5,
                        area: 200,
                        left: 5,
                        top: 10,
                        right: 24,
                        bottom: 19,
                        color: 0,
                    }],
                },
                patch: sample_patch(&frame, &cfg),
                drift: None,
                thresholds: None,
                fallback,
                mask: Some(mask),
            },
            frame: Arc::new(frame),
            patch: cfg.patch,
            max_patch_drift: 0.5,
            has_reference: false,
            profile: None,
            revision: 0,
        }
    }

    fn at(px: &[u8], x: usize, y: usize) -> [u8; 3] {
        let i = (y * 64 + x) * 3;
        [px[i], px[i + 1], px[i + 2]]
    }

    #[test]
    fn the_overlay_tints_the_mask_and_outlines_blobs_and_patch() {
        let px = overlay(&view(false));
        assert_eq!(px.len(), 64 * 48 * 3);
        // Inside the mask, away from the box's edge: tinted half-way to cyan.
        assert_eq!(at(&px, 12, 15), [50, 177, 177]);
        // The largest blob's box edge, and the untouched background.
        assert_eq!(at(&px, 5, 15), LARGEST);
        assert_eq!(at(&px, 24, 19), LARGEST);
        assert_eq!(at(&px, 40, 5), [100, 100, 100]);
        // The patch outline (white), its inside untouched.
        assert_eq!(at(&px, 50, 30), PATCH_OK);
        assert_eq!(at(&px, 59, 39), PATCH_OK);
        assert_eq!(at(&px, 55, 35), [100, 100, 100]);
        // A rejected patch is outlined red.
        assert_eq!(at(&overlay(&view(true)), 51, 31), PATCH_REJECTED);
    }

    #[test]
    fn the_mask_view_is_the_mask_in_white() {
        let px = mask_image(&view(false));
        assert_eq!(px.len(), 64 * 48);
        let ones = px.iter().filter(|&&v| v == 255).count();
        assert_eq!(ones, 200);
        assert_eq!(px[15 * 64 + 12], 255);
        assert_eq!(px[5 * 64 + 40], 0);
        assert_eq!(px[30 * 64 + 50], 128);
    }
}
