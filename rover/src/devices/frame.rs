//! A camera frame: 8-bit RGB, row-major, top row first. The simulated
//! camera renders these and a real camera driver will produce them; the
//! vision pipeline reads them.

use serde::Serialize;

/// An RGB8 image. `pixels.len() == width * height * 3` always holds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Frame {
    width: u32,
    height: u32,
    #[serde(skip)]
    pixels: Vec<u8>,
    /// Index of the frame in its stream (0, 1, 2, ...).
    pub index: u64,
}

/// A frame whose size and data disagree.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("frame of {width}x{height} needs {expected} bytes of RGB, got {actual}")]
pub struct FrameSizeError {
    pub width: u32,
    pub height: u32,
    pub expected: usize,
    pub actual: usize,
}

impl Frame {
    /// Wraps RGB data; refuses data of the wrong length or an empty size.
    pub fn from_rgb(
        width: u32,
        height: u32,
        pixels: Vec<u8>,
        index: u64,
    ) -> Result<Self, FrameSizeError> {
        let expected = width as usize * height as usize * 3;
        if width == 0 || height == 0 || pixels.len() != expected {
            return Err(FrameSizeError {
                width,
                height,
                expected,
                actual: pixels.len(),
            });
        }
        Ok(Self {
            width,
            height,
            pixels,
            index,
        })
    }

    /// A frame of one colour.
    pub fn filled(width: u32, height: u32, rgb: [u8; 3], index: u64) -> Self {
        let pixels = rgb
            .iter()
            .copied()
            .cycle()
            .take(width as usize * height as usize * 3)
            .collect();
        Self {
            width,
            height,
            pixels,
            index,
        }
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// The RGB bytes, row-major from the top-left.
    pub fn pixels(&self) -> &[u8] {
        &self.pixels
    }

    pub fn pixels_mut(&mut self) -> &mut [u8] {
        &mut self.pixels
    }

    /// The pixel at (x, y), or None outside the frame.
    pub fn get(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        Some([self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrong_sizes_are_refused() {
        assert!(Frame::from_rgb(2, 2, vec![0; 12], 0).is_ok());
        let e = Frame::from_rgb(2, 2, vec![0; 11], 0).expect_err("short");
        assert_eq!(e.expected, 12);
        assert!(Frame::from_rgb(0, 2, vec![], 0).is_err());
        let f = Frame::filled(3, 2, [1, 2, 3], 7);
        assert_eq!(f.get(2, 1), Some([1, 2, 3]));
        assert_eq!(f.get(3, 0), None);
    }
}
