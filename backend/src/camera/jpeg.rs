//! JPEG encoding of frames with the pure-Rust `jpeg-encoder` crate: its
//! AVX2 paths when built with the `simd` feature (the default) on an x86
//! CPU that has AVX2, else its scalar paths (every ARM board). Runs on the
//! server's blocking threads, never on the control loop's.

use jpeg_encoder::{ColorType, Encoder};

/// Good enough to judge a colour on the calibration page, ~30 KB a frame.
pub const QUALITY: u8 = 80;

fn encode(pixels: &[u8], width: u32, height: u32, color: ColorType) -> Result<Vec<u8>, String> {
    let (w, h) = (
        u16::try_from(width).map_err(|_| format!("frame width {width} is too large for JPEG"))?,
        u16::try_from(height)
            .map_err(|_| format!("frame height {height} is too large for JPEG"))?,
    );
    let mut out = Vec::with_capacity(pixels.len() / 8);
    Encoder::new(&mut out, QUALITY)
        .encode(pixels, w, h, color)
        .map_err(|e| format!("JPEG encoding: {e}"))?;
    Ok(out)
}

/// Row-major RGB8.
pub fn encode_rgb(pixels: &[u8], width: u32, height: u32) -> Result<Vec<u8>, String> {
    encode(pixels, width, height, ColorType::Rgb)
}

/// Row-major 8-bit grey.
pub fn encode_gray(pixels: &[u8], width: u32, height: u32) -> Result<Vec<u8>, String> {
    encode(pixels, width, height, ColorType::Luma)
}

/// Whether this build may take the encoder's SIMD paths (`simd` feature on
/// x86); the scalar paths otherwise.
pub fn simd_paths() -> bool {
    cfg!(all(
        feature = "simd",
        any(target_arch = "x86", target_arch = "x86_64")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whichever paths this build takes (scripts/test runs this with and
    /// without `simd`), the picture decodes back to what was encoded.
    #[test]
    fn frames_decode_back_to_their_colours() {
        eprintln!("jpeg: simd paths {}", simd_paths());
        let (w, h) = (64u32, 48u32);
        // Left half red, right half blue, a grey bar across the middle.
        let mut rgb = Vec::with_capacity((w * h * 3) as usize);
        for y in 0..h {
            for x in 0..w {
                let px = if (20..28).contains(&y) {
                    [128, 128, 128]
                } else if x < w / 2 {
                    [220, 30, 30]
                } else {
                    [30, 30, 220]
                };
                rgb.extend_from_slice(&px);
            }
        }
        let jpeg = encode_rgb(&rgb, w, h).expect("encodes");
        let back = image::load_from_memory(&jpeg).expect("decodes").to_rgb8();
        assert_eq!(back.dimensions(), (w, h));
        for (x, y, want) in [
            (8, 4, [220u8, 30, 30]),
            (56, 40, [30, 30, 220]),
            (32, 24, [128, 128, 128]),
        ] {
            let got = back.get_pixel(x, y).0;
            for c in 0..3 {
                assert!(
                    (i32::from(got[c]) - i32::from(want[c])).abs() <= 12,
                    "({x},{y}): {got:?} for {want:?}"
                );
            }
        }
        let grey = encode_gray(&vec![200u8; (w * h) as usize], w, h).expect("encodes");
        let back = image::load_from_memory(&grey).expect("decodes").to_luma8();
        assert!(back.pixels().all(|p| (i32::from(p.0[0]) - 200).abs() <= 3));
        assert!(encode_rgb(&[0; 3], 70_000, 1).is_err());
    }
}
