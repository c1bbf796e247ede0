//! Sunlight and skylight from the sun's elevation and azimuth.
//!
//! Direct sun is white-ish at noon and dims and reddens as it gets low (the
//! light crosses more air: per-channel extinction times the Kasten-Young air
//! mass); skylight is bluish and weakens more slowly, so low sun makes light
//! both dimmer and more directional: what faces the sun and what does not
//! differ most early and late in the day (thesis 4.2). Shading is Lambert:
//! `albedo * (sun * max(0, n . s) + sky * sky_view)`. A camera with fixed
//! gain (no auto-exposure) sees all of it, as the thesis's camera did.

use crate::sim::scenario::LightingParams;

/// Linear RGB.
pub type Rgb = [f32; 3];

/// Linear-RGB value of one unit of irradiance on a white surface, before
/// exposure: chosen so the noon playa lands around 200 of 255.
const GAIN: f32 = 0.78;

/// Per-channel optical depth at one air mass: blue scatters most.
const TAU: [f64; 3] = [0.05, 0.10, 0.22];

#[derive(Debug, Clone, Copy)]
pub struct Light {
    /// Unit vector towards the sun (x East, y North, z up).
    pub sun_dir: [f32; 3],
    /// Direct irradiance, exposure included (zero with the sun down).
    pub sun: Rgb,
    /// Skylight on a surface that sees the whole sky, exposure included.
    pub sky: Rgb,
    /// Sky radiance at the horizon and at the zenith, for the sky itself.
    pub sky_horizon: Rgb,
    pub sky_zenith: Rgb,
    pub elevation_deg: f64,
}

impl Light {
    pub fn new(l: &LightingParams, exposure: f64) -> Self {
        let el = l.sun_elevation_deg.clamp(-90.0, 90.0);
        let (se, ce) = el.to_radians().sin_cos();
        let (sa, ca) = l.sun_azimuth_deg.to_radians().sin_cos();
        let sun_dir = [(ce * sa) as f32, (ce * ca) as f32, se as f32];
        let g = GAIN * exposure as f32;
        // Air mass is undefined below the horizon; a sun below it gives no
        // direct light anyway (faded in over the first two degrees).
        let e = el.max(0.0);
        let air_mass = 1.0 / (e.to_radians().sin() + 0.50572 * (e + 6.07995).powf(-1.6364));
        let up = ((el + 1.0) / 3.0).clamp(0.0, 1.0);
        let sun = std::array::from_fn(|c| {
            // Normalised so the noon sun's red channel is one unit.
            let t = (-TAU[c] * (air_mass - 1.0)).exp() * (-(TAU[c] - TAU[0])).exp();
            (t * up) as f32 * g
        });
        // Skylight: strong by day, a twilight glow down to -10 degrees.
        let level = if el > 0.0 {
            0.10 + 0.22 * se.powf(0.6)
        } else {
            0.10 * (1.0 + el / 11.0).max(0.05)
        } as f32;
        let warm = ((15.0 - el) / 15.0).clamp(0.0, 1.0) as f32;
        let blue = [0.72, 0.84, 1.0];
        // A low sun warms the skylight a little too (red only).
        let sky = std::array::from_fn(|c| {
            let warmth = if c == 0 { 1.0 + 0.15 * warm } else { 1.0 };
            blue[c] * level * g * warmth
        });
        // The sky as seen: bright, whitish at the horizon (warmer at low sun),
        // deeper blue overhead; scaled with daylight.
        let bright = (0.30 + 0.9 * (se.max(0.0)).powf(0.5)).min(1.1) as f32 * level / 0.32;
        let h_day = [0.80, 0.85, 0.92];
        let h_low = [0.95, 0.74, 0.55];
        let sky_horizon = std::array::from_fn(|c| {
            (h_day[c] * (1.0 - 0.6 * warm) + h_low[c] * 0.6 * warm) * bright * g
        });
        let z = [0.30, 0.46, 0.82];
        let sky_zenith = std::array::from_fn(|c| z[c] * bright * g);
        Self {
            sun_dir,
            sun,
            sky,
            sky_horizon,
            sky_zenith,
            elevation_deg: el,
        }
    }

    /// Lambert shading of a surface with unit normal `n`. `sky_view` is the
    /// fraction of the sky it sees; `sunlit` is false in shadow.
    #[inline]
    pub fn shade(&self, albedo: Rgb, n: [f32; 3], sky_view: f32, sunlit: bool) -> Rgb {
        let cos = if sunlit {
            (n[0] * self.sun_dir[0] + n[1] * self.sun_dir[1] + n[2] * self.sun_dir[2]).max(0.0)
        } else {
            0.0
        };
        std::array::from_fn(|c| albedo[c] * (self.sun[c] * cos + self.sky[c] * sky_view))
    }

    /// Whether the sun is high enough to cast shadows worth drawing.
    pub fn casts_shadows(&self) -> bool {
        self.elevation_deg > 1.0
    }
}

/// Linear blend `a + (b - a) * t`.
#[inline]
pub fn lerp(a: Rgb, b: Rgb, t: f32) -> Rgb {
    std::array::from_fn(|c| a[c] + (b[c] - a[c]) * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(el: f64) -> Light {
        Light::new(
            &LightingParams {
                sun_elevation_deg: el,
                sun_azimuth_deg: 180.0,
            },
            1.0,
        )
    }

    #[test]
    fn low_sun_is_dimmer_warmer_and_more_directional() {
        let (noon, low) = (at(70.0), at(8.0));
        assert!(low.sun[0] < noon.sun[0]);
        assert!(
            low.sun[2] / low.sun[0] < noon.sun[2] / noon.sun[0],
            "warmer"
        );
        // Directional: a face turned to the sun against one turned away.
        let ratio = |l: &Light| {
            let n = [0.0, -1.0, 0.0];
            let lit = l.shade([1.0; 3], n, 0.5, true)[0];
            let away = l.shade([1.0; 3], [0.0, 1.0, 0.0], 0.5, true)[0];
            lit / away
        };
        assert!(ratio(&low) > ratio(&noon));
        let night = at(-8.0);
        assert_eq!(night.sun, [0.0; 3]);
        assert!(night.sky[2] > 0.0);
    }
}
