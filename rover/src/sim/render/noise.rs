//! Cheap, stateless per-pixel noise. Each value is a hash of (seed, frame
//! index, pixel), never a draw from a running random stream, so a frame's
//! noise does not depend on which frames were rendered before it, and
//! rendering (or not) never shifts any other component's randomness.

/// splitmix64's finaliser: a good 64-bit mix in a handful of operations.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// The key of one frame's noise field.
pub fn frame_key(seed: u64, frame_index: u64) -> u64 {
    mix64(mix64(seed ^ 0x00CA_4E7A_u64).wrapping_add(frame_index.wrapping_mul(GOLDEN)))
}

/// 64 random bits for pixel `i` of the frame with key `key`.
#[inline]
pub fn pixel_bits(key: u64, i: u64) -> u64 {
    mix64(key.wrapping_add(i.wrapping_mul(GOLDEN)))
}

/// Sensor noise as integer offsets in 8-bit counts: each channel is one
/// uniform byte of a hash scaled to standard deviation `sigma`. One hash
/// serves a pair of pixels (six bytes), which halves the cost.
#[derive(Debug, Clone, Copy)]
pub struct PixelNoise {
    key: u64,
    /// sigma / sd(uniform byte), in 1/256 units.
    scale_q8: i32,
}

impl PixelNoise {
    pub fn new(key: u64, sigma: f64) -> Self {
        // A uniform byte centred on 128 has standard deviation 73.9.
        // Clamped so the noise stays inside the encoder's headroom.
        let scale_q8 = (sigma.clamp(0.0, 64.0) / 73.9 * 256.0).round() as i32;
        Self { key, scale_q8 }
    }

    /// Noise of pixels `2 * pair` and `2 * pair + 1`, channels in order.
    #[inline]
    pub fn pair(&self, pair: u64) -> [i32; 6] {
        let bits = pixel_bits(self.key, pair);
        std::array::from_fn(|k| {
            let b = ((bits >> (8 * k)) & 0xFF) as i32 - 128;
            (b * self.scale_q8 + 128) >> 8
        })
    }
}

/// A uniform value in [-1, 1) for integer lattice point (i, j) of a field
/// keyed by `key` (ground texture, hill profile).
#[inline]
pub fn lattice(key: u64, i: i64, j: i64) -> f32 {
    let h = mix64(
        key ^ (i as u64).wrapping_mul(GOLDEN) ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
    );
    (h >> 40) as f32 / (1u64 << 23) as f32 - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_a_pure_function_of_its_inputs() {
        let k = frame_key(7, 3);
        assert_eq!(k, frame_key(7, 3));
        assert_ne!(k, frame_key(7, 4));
        assert_ne!(k, frame_key(8, 3));
        assert_eq!(pixel_bits(k, 10), pixel_bits(k, 10));
        assert_ne!(pixel_bits(k, 10), pixel_bits(k, 11));
    }

    #[test]
    fn pixel_noise_has_the_configured_spread_and_zero_mean() {
        let n = PixelNoise::new(frame_key(1, 0), 3.0);
        let (mut sum, mut sum2, count) = (0.0f64, 0.0f64, 20_000u64);
        for i in 0..count {
            for v in n.pair(i) {
                sum += v as f64;
                sum2 += (v as f64).powi(2);
            }
        }
        let m = sum / (6 * count) as f64;
        let sd = (sum2 / (6 * count) as f64 - m * m).sqrt();
        assert!(m.abs() < 0.05, "mean {m}");
        assert!((sd - 3.0).abs() < 0.15, "sd {sd}");
        assert_eq!(PixelNoise::new(frame_key(1, 0), 0.0).pair(5), [0; 6]);
    }
}
