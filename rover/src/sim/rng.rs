//! Random streams for the simulated world. Every component draws from its
//! own ChaCha8 stream derived from the run's seed, so that adding a device or
//! changing one device's rate never changes what another component sees
//! (the wind of seed 7 is the wind of seed 7, whatever the GPS does).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// One stream per component. The numbers are part of the run's identity:
/// never renumber an existing stream, only add new ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    Wind = 1,
    Cansat = 2,
    Gps = 3,
    Compass = 4,
    Beacon = 5,
    Sonar = 6,
}

/// The component's generator for this seed.
pub fn stream(seed: u64, which: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(which as u64);
    rng
}

/// The field profile's streams (`field.rs`), numbered apart from the
/// nominal components' so that no nominal stream ever changes. Same rule:
/// never renumber, only add.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldStream {
    Weather = 101,
    Light = 102,
    Camera = 103,
    Canopy = 104,
    FaultTimes = 105,
    Compass = 106,
    GpsEvents = 107,
    Terrain = 108,
    Clouds = 109,
    Basket = 110,
    FirstFix = 111,
    GpsNoise = 112,
    CompassNoise = 113,
    Grasp = 114,
    Flag = 115,
    Start = 116,
}

/// The field realism's generator for this seed.
pub fn field_stream(seed: u64, which: FieldStream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(which as u64);
    rng
}

/// A zero-mean normal sample with standard deviation `sigma`; a zero sigma
/// still consumes a draw so that streams stay aligned whatever the settings.
pub fn normal(rng: &mut ChaCha8Rng, sigma: f64) -> f64 {
    let z: f64 = rng.sample(StandardNormal);
    z * sigma
}

/// A uniform sample in [0, 1).
pub fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    rng.random::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<f64> = (0..4)
            .map(|_| uniform(&mut stream(3, Stream::Wind)))
            .collect();
        let b: Vec<f64> = (0..4)
            .map(|_| uniform(&mut stream(3, Stream::Wind)))
            .collect();
        assert_eq!(a, b);
        let mut w = stream(3, Stream::Wind);
        let mut g = stream(3, Stream::Gps);
        assert_ne!(uniform(&mut w), uniform(&mut g));
        assert_ne!(
            uniform(&mut stream(3, Stream::Wind)),
            uniform(&mut stream(4, Stream::Wind))
        );
    }
}
