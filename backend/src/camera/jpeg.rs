//! JPEG encoding of frames with the pure-Rust `jpeg-encoder` crate (its
//! AVX2 paths when the CPU has them). Runs on the server's blocking
//! threads, never on the control loop's.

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
