//! From what OpenCV decodes (BGR, or grey, at whatever size the camera
//! chose) to the vision pipeline's `Frame` (RGB8 at the configured size).
//!
//! Size: a camera that cannot deliver the configured size gets the nearest
//! mode it has. A frame with the configured aspect ratio (within 1%) is
//! scaled to it with area averaging, which keeps the sample patch and the
//! parachute where the vision config expects them. Any other shape is
//! refused with both sizes named: stretching it would move the patch
//! rectangle off the fabric and bend `camera_attract`'s bearings.

use crate::devices::Frame;
use opencv::core::{self, Mat, Size};
use opencv::imgproc;
use opencv::prelude::*;

/// Largest relative difference of aspect ratios that still scales.
const ASPECT_TOLERANCE: f64 = 0.01;

pub fn to_frame(image: &Mat, width: u32, height: u32, index: u64) -> Result<Frame, String> {
    if image.empty() {
        return Err("the camera delivered an empty image".into());
    }
    let code = match image.typ() {
        core::CV_8UC3 => imgproc::COLOR_BGR2RGB,
        core::CV_8UC1 => imgproc::COLOR_GRAY2RGB,
        other => {
            let name = core::type_to_string(other).unwrap_or_else(|_| other.to_string());
            return Err(format!(
                "the camera delivered {name} pixels (8-bit BGR or grey expected)"
            ));
        }
    };
    let (got_w, got_h) = (image.cols(), image.rows());
    let cv = |e: opencv::Error| format!("converting a {got_w}x{got_h} frame: {}", e.message);
    let mut rgb = Mat::default();
    if (got_w as u32, got_h as u32) == (width, height) {
        imgproc::cvt_color_def(image, &mut rgb, code).map_err(cv)?;
    } else {
        let aspect = (f64::from(got_w) * f64::from(height)) / (f64::from(got_h) * f64::from(width));
        if (aspect - 1.0).abs() > ASPECT_TOLERANCE {
            return Err(format!(
                "the camera delivers {got_w}x{got_h}, which does not scale to the configured \
                 {width}x{height} (another aspect ratio): choose a size the camera has in [vision]"
            ));
        }
        let mut scaled = Mat::default();
        imgproc::resize(
            image,
            &mut scaled,
            Size::new(width as i32, height as i32),
            0.0,
            0.0,
            imgproc::INTER_AREA,
        )
        .map_err(cv)?;
        imgproc::cvt_color_def(&scaled, &mut rgb, code).map_err(cv)?;
    }
    // A freshly allocated output is continuous; clone if a backend ever
    // hands back something else.
    let rgb = if rgb.is_continuous() {
        rgb
    } else {
        rgb.try_clone().map_err(cv)?
    };
    let bytes = rgb.data_bytes().map_err(cv)?.to_vec();
    Frame::from_rgb(width, height, bytes, index).map_err(|e| e.to_string())
}

#[cfg(test)]
pub(super) mod testing {
    use super::*;

    /// A `Frame` as the BGR image a camera would deliver.
    pub fn to_bgr(frame: &Frame) -> Mat {
        let mut rgb = Mat::new_rows_cols_with_default(
            frame.height() as i32,
            frame.width() as i32,
            core::CV_8UC3,
            core::Scalar::all(0.0),
        )
        .expect("mat");
        rgb.data_bytes_mut()
            .expect("continuous")
            .copy_from_slice(frame.pixels());
        let mut bgr = Mat::default();
        imgproc::cvt_color_def(&rgb, &mut bgr, imgproc::COLOR_RGB2BGR).expect("cvt");
        bgr
    }
}

#[cfg(test)]
mod tests {
    use super::testing::to_bgr;
    use super::*;

    fn gradient(w: u32, h: u32) -> Frame {
        let mut px = Vec::new();
        for y in 0..h {
            for x in 0..w {
                px.extend_from_slice(&[(x % 256) as u8, (y % 256) as u8, 200]);
            }
        }
        Frame::from_rgb(w, h, px, 0).expect("frame")
    }

    #[test]
    fn bgr_becomes_rgb_pixel_for_pixel() {
        let f = gradient(64, 48);
        let back = to_frame(&to_bgr(&f), 64, 48, 7).expect("converts");
        assert_eq!(back.pixels(), f.pixels());
        assert_eq!(back.index, 7);
    }

    #[test]
    fn grey_images_become_grey_rgb() {
        let g = Mat::new_rows_cols_with_default(48, 64, core::CV_8UC1, core::Scalar::all(90.0))
            .expect("mat");
        let f = to_frame(&g, 64, 48, 0).expect("converts");
        assert_eq!(f.get(10, 10), Some([90, 90, 90]));
    }

    #[test]
    fn the_same_shape_is_scaled_and_another_is_refused() {
        // 128x96 of uniform colour scales to 64x48 of the same colour.
        let big = Frame::filled(128, 96, [250, 120, 30], 0);
        let f = to_frame(&to_bgr(&big), 64, 48, 0).expect("scales");
        assert_eq!((f.width(), f.height()), (64, 48));
        assert_eq!(f.get(31, 20), Some([250, 120, 30]));

        let wide = Frame::filled(128, 72, [1, 2, 3], 0);
        let e = to_frame(&to_bgr(&wide), 64, 48, 0).unwrap_err();
        assert!(e.contains("128x72") && e.contains("64x48"), "{e}");
    }

    #[test]
    fn other_pixel_types_and_empty_images_are_refused() {
        let f32_img = Mat::new_rows_cols_with_default(4, 4, core::CV_32FC3, core::Scalar::all(0.5))
            .expect("mat");
        let e = to_frame(&f32_img, 4, 4, 0).unwrap_err();
        assert!(e.contains("CV_32FC3"), "{e}");
        let e = to_frame(&Mat::default(), 4, 4, 0).unwrap_err();
        assert!(e.contains("empty"), "{e}");
    }
}
