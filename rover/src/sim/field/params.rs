//! The `[field]` section (`FieldParams`, every realism off by default) and
//! `drawn_for_seed`, which turns the per-seed draws into an ordinary
//! scenario before the world is built.

use crate::geo::{bearing_deg_to_heading, Point, UtmZone};
use crate::sim::rng::{field_stream, normal, uniform, FieldStream};
use crate::sim::scenario::Scenario;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The `[field]` section: every realism of the field profile, all off by
/// default. Documented field by field in `scenarios/README.md`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FieldParams {
    pub compass: FieldCompass,
    pub gps: FieldGps,
    pub flag: FieldFlag,
    pub start: FieldStart,
    pub terrain: FieldTerrain,
    pub weather: FieldWeather,
    pub light: FieldLight,
    pub camera: FieldCamera,
    pub pickup: FieldPickup,
    pub basket: FieldBasket,
    pub beacon: FieldBeacon,
    pub faults: FieldFaults,
}

/// The compass as the CMPS03 behaves on a real rover.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FieldCompass {
    /// Magnetic declination, degrees East of true North (White Lake ~13).
    pub declination_deg: f64,
    /// The compass points at true North, not grid North: readings are off
    /// by the UTM grid convergence at the start (~1.9 degrees at White Lake).
    pub grid_convergence: bool,
    /// Heading error per degree of sideways tilt (a compass without tilt
    /// compensation under a steep field line: ~tan(65 deg) = 2.1).
    pub tilt_deg_per_deg: f64,
    /// Heading error per ampere drawn by the motors.
    pub motor_deg_per_amp: f64,
    /// Compass resets at random times (Poisson), per hour of mission time.
    pub resets_per_hour: f64,
}

/// The rover's GPS on a lake bed with few reflectors but a real sky.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FieldGps {
    /// Multipath episodes per hour: the fix jumps by a bias for a while.
    pub multipath_per_hour: f64,
    /// Size of a multipath jump, per axis (1 sigma), m.
    pub multipath_m: f64,
    /// Mean length of a multipath episode, s.
    pub multipath_s: f64,
    /// Satellites come and go: the count wanders between 4 and 11 and the
    /// noise grows with the HDOP it gives.
    pub quality_varies: bool,
    /// Short outages (no fix at all) per hour.
    pub outages_per_hour: f64,
    /// Mean length of an outage, s.
    pub outage_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FieldFlag {
    /// The flag's position in the scenario is what the team surveyed with a
    /// handheld GPS; the real flag is off by this much per axis (1 sigma).
    pub survey_sigma_m: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FieldStart {
    /// The start's `bearing_deg` is where the team sighted the rover
    /// facing; it really faces off by this much, degrees (1 sigma).
    pub bearing_sigma_deg: f64,
}

/// Gentle slopes and a loose surface.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FieldTerrain {
    /// Steepest slope of the rolling ground, degrees (0: flat).
    pub slope_deg: f64,
    /// Length of the rolls, m (used when `slope_deg` > 0).
    pub wavelength_m: f64,
    /// Fraction of the tracks' motion lost to slip on the flat.
    pub slip: f64,
    /// Extra slip per degree of uphill slope.
    pub slip_per_deg: f64,
}

/// Per-seed weather: the wind of each run, drawn from a range.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FieldWeather {
    /// Mean wind speed drawn uniformly in [min, max] per seed (both 0: the
    /// scenario's `[wind]` as written).
    pub wind_min_mps: f64,
    pub wind_max_mps: f64,
    /// The wind's direction varies by up to this much either way.
    pub wind_from_spread_deg: f64,
    /// Move the release point with the drawn wind so that the CanSat still
    /// lands around the scenario's nominal landing point.
    pub keep_landing: bool,
}

/// Light that changes.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FieldLight {
    /// Sun elevation at the start drawn in [min, max] per seed (both 0:
    /// the scenario's `[lighting]`).
    pub sun_elevation_min_deg: f64,
    pub sun_elevation_max_deg: f64,
    /// Sun azimuth at the start drawn in [min, max] (both 0: as written).
    pub sun_azimuth_min_deg: f64,
    pub sun_azimuth_max_deg: f64,
    /// The sun moves during the run, degrees per hour (afternoon: the
    /// elevation falls, the azimuth grows).
    pub sun_elevation_dph: f64,
    pub sun_azimuth_dph: f64,
    /// Clouds: the deepest dimming a passing cloud gives (0..1).
    pub clouds: f64,
    /// Typical time between clouds, s.
    pub cloud_period_s: f64,
    /// The pre-run patch calibration was taken this many hours before the
    /// start, under the sun of then (0: at the start, in the run's light).
    pub calibration_hours_before: f64,
}

/// The camera as mounted.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FieldCamera {
    /// The real downward tilt differs from the configured one by a per-seed
    /// draw in [-x, x] degrees (the mount's tolerance).
    pub tilt_error_deg: f64,
    /// Chance per seed of an orange-ish blob on the hills, at a random bearing.
    pub hill_blob_probability: f64,
    /// The blob's height relative to its nominal place just above the
    /// horizon, drawn in [min, max] degrees (negative: below the horizon).
    pub hill_raise_min_deg: f64,
    pub hill_raise_max_deg: f64,
}

/// Picking up the can.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FieldPickup {
    /// A grab within reach succeeds with probability
    /// `grasp_base * (1 - 0.5 aim^2) - grasp_wind_per_mps * wind`, where
    /// aim is the can's angle off the arm's axis over the arm's half-angle
    /// (0 = off: a grab within reach always succeeds).
    pub grasp_base: f64,
    pub grasp_wind_per_mps: f64,
    /// The canopy lies up to this far downwind of the can (drawn per seed).
    pub canopy_offset_max_m: f64,
    /// Above this wind the canopy drags the landed CanSat downwind (0: off).
    pub drag_above_mps: f64,
    /// Drag speed per m/s of wind above the threshold, m/s.
    pub drag_mps_per_mps: f64,
    /// The canopy collapses after dragging this far, m.
    pub drag_max_m: f64,
}

/// The basket sensor (contact switch) failing.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FieldBasket {
    /// Chance per seed that the sensor fails during the run: stuck open,
    /// stuck closed or a dead line, at a time drawn in the first hour.
    pub fault_probability: f64,
    /// Fraction of tenth-of-a-second slots in which the switch bounces and
    /// reads the opposite.
    pub flicker: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FieldBeacon {
    /// The CanSat's GPS needs a first fix after release before the beacon
    /// reports: drawn in [0.5, 1.5] times this, s (0: reports at once).
    pub first_fix_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FieldFaults {
    /// Each `[[faults]]` entry starts at `at_s` plus a per-seed draw in
    /// [0, jitter_s].
    pub jitter_s: f64,
}

impl FieldParams {
    /// Whether any realism is on (the nominal scenarios: none).
    pub fn any(&self) -> bool {
        *self != FieldParams::default()
    }

    /// The first field out of range, as (field, message).
    pub fn check(&self) -> Result<(), (String, String)> {
        let c = &self.compass;
        let g = &self.gps;
        let t = &self.terrain;
        let w = &self.weather;
        let l = &self.light;
        let k = &self.camera;
        let p = &self.pickup;
        let b = &self.basket;
        let checks: &[(&str, f64, f64, f64)] = &[
            ("compass.declination_deg", c.declination_deg, -180.0, 180.0),
            ("compass.tilt_deg_per_deg", c.tilt_deg_per_deg, 0.0, 10.0),
            ("compass.motor_deg_per_amp", c.motor_deg_per_amp, 0.0, 10.0),
            ("compass.resets_per_hour", c.resets_per_hour, 0.0, 100.0),
            ("gps.multipath_per_hour", g.multipath_per_hour, 0.0, 1000.0),
            ("gps.multipath_m", g.multipath_m, 0.0, 100.0),
            ("gps.multipath_s", g.multipath_s, 0.0, 3600.0),
            ("gps.outages_per_hour", g.outages_per_hour, 0.0, 1000.0),
            ("gps.outage_s", g.outage_s, 0.0, 600.0),
            ("flag.survey_sigma_m", self.flag.survey_sigma_m, 0.0, 50.0),
            (
                "start.bearing_sigma_deg",
                self.start.bearing_sigma_deg,
                0.0,
                45.0,
            ),
            ("terrain.slope_deg", t.slope_deg, 0.0, 20.0),
            ("terrain.wavelength_m", t.wavelength_m, 0.0, 10_000.0),
            ("terrain.slip", t.slip, 0.0, 0.5),
            ("terrain.slip_per_deg", t.slip_per_deg, 0.0, 0.1),
            ("weather.wind_min_mps", w.wind_min_mps, 0.0, 40.0),
            ("weather.wind_max_mps", w.wind_max_mps, 0.0, 40.0),
            (
                "weather.wind_from_spread_deg",
                w.wind_from_spread_deg,
                0.0,
                180.0,
            ),
            (
                "light.sun_elevation_min_deg",
                l.sun_elevation_min_deg,
                -10.0,
                90.0,
            ),
            (
                "light.sun_elevation_max_deg",
                l.sun_elevation_max_deg,
                -10.0,
                90.0,
            ),
            (
                "light.sun_azimuth_min_deg",
                l.sun_azimuth_min_deg,
                0.0,
                360.0,
            ),
            (
                "light.sun_azimuth_max_deg",
                l.sun_azimuth_max_deg,
                0.0,
                360.0,
            ),
            ("light.sun_elevation_dph", l.sun_elevation_dph, -30.0, 30.0),
            ("light.sun_azimuth_dph", l.sun_azimuth_dph, -60.0, 60.0),
            ("light.clouds", l.clouds, 0.0, 0.9),
            ("light.cloud_period_s", l.cloud_period_s, 0.0, 36_000.0),
            (
                "light.calibration_hours_before",
                l.calibration_hours_before,
                0.0,
                12.0,
            ),
            ("camera.tilt_error_deg", k.tilt_error_deg, 0.0, 10.0),
            (
                "camera.hill_blob_probability",
                k.hill_blob_probability,
                0.0,
                1.0,
            ),
            (
                "camera.hill_raise_min_deg",
                k.hill_raise_min_deg,
                -10.0,
                10.0,
            ),
            (
                "camera.hill_raise_max_deg",
                k.hill_raise_max_deg,
                -10.0,
                10.0,
            ),
            ("pickup.grasp_base", p.grasp_base, 0.0, 1.0),
            ("pickup.grasp_wind_per_mps", p.grasp_wind_per_mps, 0.0, 1.0),
            (
                "pickup.canopy_offset_max_m",
                p.canopy_offset_max_m,
                0.0,
                5.0,
            ),
            ("pickup.drag_above_mps", p.drag_above_mps, 0.0, 40.0),
            ("pickup.drag_mps_per_mps", p.drag_mps_per_mps, 0.0, 5.0),
            ("pickup.drag_max_m", p.drag_max_m, 0.0, 1000.0),
            ("basket.fault_probability", b.fault_probability, 0.0, 1.0),
            ("basket.flicker", b.flicker, 0.0, 0.5),
            ("beacon.first_fix_s", self.beacon.first_fix_s, 0.0, 3600.0),
            ("faults.jitter_s", self.faults.jitter_s, 0.0, 86_400.0),
        ];
        for &(name, v, lo, hi) in checks {
            if !v.is_finite() || v < lo || v > hi {
                return Err((
                    format!("field.{name}"),
                    format!("{v} is out of range {lo}..={hi}"),
                ));
            }
        }
        for (name, lo, hi) in [
            ("weather.wind_min_mps", w.wind_min_mps, w.wind_max_mps),
            (
                "light.sun_elevation_min_deg",
                l.sun_elevation_min_deg,
                l.sun_elevation_max_deg,
            ),
            (
                "light.sun_azimuth_min_deg",
                l.sun_azimuth_min_deg,
                l.sun_azimuth_max_deg,
            ),
            (
                "camera.hill_raise_min_deg",
                k.hill_raise_min_deg,
                k.hill_raise_max_deg,
            ),
        ] {
            if lo > hi {
                return Err((
                    format!("field.{name}"),
                    format!("{lo} is above its max {hi}"),
                ));
            }
        }
        Ok(())
    }
}

/// A uniform draw in [lo, hi].
pub(super) fn between(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * uniform(rng)
}

/// The scenario this seed runs in: `[field]`'s per-seed draws applied to
/// the wind, release point, sun, camera tilt, hill blob, canopy and fault
/// times, and the draw ranges cleared (so applying it twice is applying it
/// once). Without a `[field]` section it is the scenario as written.
pub fn drawn_for_seed(s: &Scenario, seed: u64, zone: UtmZone) -> Scenario {
    let mut out = s.clone();
    let f = s.field;
    if !f.any() {
        return out;
    }
    let w = f.weather;
    if w.wind_max_mps > 0.0 || w.wind_from_spread_deg > 0.0 {
        let mut rng = field_stream(seed, FieldStream::Weather);
        let speed = if w.wind_max_mps > 0.0 {
            between(&mut rng, w.wind_min_mps, w.wind_max_mps)
        } else {
            s.wind.speed_mps
        };
        let from = s.wind.from_deg + between(&mut rng, -1.0, 1.0) * w.wind_from_spread_deg;
        out.wind.speed_mps = speed;
        out.wind.from_deg = from.rem_euclid(360.0);
        if w.keep_landing {
            // Nominal landing = release + mean drift; keep it, move the release.
            let fall_s = s.cansat.release_alt_agl_m / s.cansat.descent_mps;
            let drift = |speed: f64, from: f64| {
                let toward = bearing_deg_to_heading(from + 180.0);
                Point::default().offset(toward, speed * fall_s)
            };
            let release = zone.to_point(s.release_lat_lon()).ok();
            if let Some(r) = release {
                let d0 = drift(s.wind.speed_mps, s.wind.from_deg);
                let d1 = drift(speed, out.wind.from_deg);
                let moved = Point::new(r.x + d0.x - d1.x, r.y + d0.y - d1.y);
                if let Ok(ll) = zone.to_lat_lon(moved) {
                    out.cansat.release_lat = ll.lat;
                    out.cansat.release_lon = ll.lon;
                }
            }
        }
    }
    let l = f.light;
    let mut rng = field_stream(seed, FieldStream::Light);
    let el = between(&mut rng, l.sun_elevation_min_deg, l.sun_elevation_max_deg);
    let az = between(&mut rng, l.sun_azimuth_min_deg, l.sun_azimuth_max_deg);
    if l.sun_elevation_max_deg != 0.0 || l.sun_elevation_min_deg != 0.0 {
        out.lighting.sun_elevation_deg = el;
    }
    if l.sun_azimuth_max_deg != 0.0 || l.sun_azimuth_min_deg != 0.0 {
        out.lighting.sun_azimuth_deg = az;
    }
    let c = f.camera;
    let mut rng = field_stream(seed, FieldStream::Camera);
    let tilt = between(&mut rng, -1.0, 1.0) * c.tilt_error_deg;
    out.camera.tilt_deg = s.camera.tilt_deg + tilt;
    let blob = uniform(&mut rng) < c.hill_blob_probability;
    let bearing = 360.0 * uniform(&mut rng);
    let raise = between(&mut rng, c.hill_raise_min_deg, c.hill_raise_max_deg);
    if blob {
        out.camera_options.hill_blob = true;
        out.camera_options.hill_blob_bearing_deg = bearing;
        out.camera_options.hill_blob_raise_deg = raise;
    }
    let p = f.pickup;
    let mut rng = field_stream(seed, FieldStream::Canopy);
    if p.canopy_offset_max_m > 0.0 {
        // Downwind of the can (the canopy pulls away from it), give or take.
        out.camera_options.chute_offset_m = p.canopy_offset_max_m * uniform(&mut rng);
        out.camera_options.chute_offset_bearing_deg =
            (out.wind.from_deg + 180.0 + normal(&mut rng, 20.0)).rem_euclid(360.0);
    }
    let mut rng = field_stream(seed, FieldStream::FaultTimes);
    for fault in &mut out.faults {
        fault.at_s += f.faults.jitter_s * uniform(&mut rng);
    }
    // The draws are made: the scenario now says what this seed's world is,
    // so drawing again (the world does, on whatever it is given) changes
    // nothing, and a written-out copy reproduces the run.
    out.field.weather = FieldWeather::default();
    let l = &mut out.field.light;
    l.sun_elevation_min_deg = 0.0;
    l.sun_elevation_max_deg = 0.0;
    l.sun_azimuth_min_deg = 0.0;
    l.sun_azimuth_max_deg = 0.0;
    out.field.camera = FieldCamera::default();
    out.field.pickup.canopy_offset_max_m = 0.0;
    out.field.faults = FieldFaults::default();
    out
}
