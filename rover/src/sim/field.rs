//! The harder world of the `field` profile: what made White Lake harder
//! than the nominal simulation (thesis chapter 4), each behind a scenario
//! field in `[field]` whose default is off, so the nominal scenarios run
//! exactly as they did before this existed.
//!
//! Two parts:
//! - [`FieldParams`]: the `[field]` section, and [`drawn_for_seed`], which
//!   turns the per-seed draws (wind, sun, camera tilt, hill blob, fault
//!   times, canopy offset) into an ordinary scenario before the world is
//!   built;
//! - [`FieldModel`]: what changes during a run (compass declination,
//!   convergence, tilt and motor errors and resets; GPS multipath, quality
//!   and outages; terrain slope and slip; clouds and the moving sun; grasp
//!   success; canopy drag; basket sensor faults; the CanSat's first fix),
//!   asked by the world as it steps.
//!
//! Every draw comes from streams of its own (`rng::field_stream`), never
//! from the nominal components' streams, so turning one realism on changes
//! neither the nominal streams nor the other realisms' draws.

use super::rng::{field_stream, normal, uniform, FieldStream};
use super::scenario::{LightingParams, RoverParams, Scenario};
use crate::devices::{DeviceError, DeviceErrorKind};
use crate::geo::{
    bearing_deg_to_heading, heading_to_bearing_deg, wrap_angle, LatLon, Point, UtmZone,
};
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
fn between(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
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

/// One random episode: from `at` for `len` seconds, with a value.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Episode {
    at: f64,
    len: f64,
    value: (f64, f64),
}

impl Episode {
    fn active(&self, t: f64) -> bool {
        t >= self.at && t < self.at + self.len
    }
}

/// Poisson episodes over `horizon` seconds: times, lengths (exponential
/// around `mean_len`) and values from `value`.
fn episodes(
    rng: &mut ChaCha8Rng,
    per_hour: f64,
    mean_len: f64,
    horizon: f64,
    mut value: impl FnMut(&mut ChaCha8Rng) -> (f64, f64),
) -> Vec<Episode> {
    let mut out = Vec::new();
    if per_hour <= 0.0 {
        return out;
    }
    let mean_gap = 3600.0 / per_hour;
    let mut t = 0.0;
    loop {
        t += -mean_gap * (1.0 - uniform(rng)).ln();
        if t > horizon || out.len() > 10_000 {
            return out;
        }
        let len = -mean_len * (1.0 - uniform(rng)).ln();
        let v = value(rng);
        out.push(Episode {
            at: t,
            len,
            value: v,
        });
    }
}

/// What a compass reset does.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Reset {
    /// From then on the readings are off by this much (degrees).
    Bias(f64),
    /// The value freezes for a while.
    Frozen { until: f64 },
    /// Readings are random for a while.
    Garbage { until: f64 },
}

/// A basket sensor failure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BasketFault {
    StuckOpen,
    StuckClosed,
    Dead,
}

/// The field realism's state during a run.
#[derive(Debug, Clone)]
pub struct FieldModel {
    p: FieldParams,
    rover: RoverParams,
    seed: u64,
    /// Grid bearing of true North minus declination: what the compass reads
    /// on top of the grid bearing (degrees, negative).
    magnetic_offset_deg: f64,
    /// Sign of the motor's field on the compass (per seed).
    motor_sign: f64,
    resets: Vec<(f64, Reset)>,
    multipath: Vec<Episode>,
    outages: Vec<Episode>,
    /// Satellite count changes: (time, count).
    sats: Vec<(f64, u8)>,
    /// Rolling ground: (wave vector x, y in rad/m, amplitude m, phase).
    waves: Vec<(f64, f64, f64, f64)>,
    /// Clouds: (time of the cloud's middle, half-length s, depth).
    clouds: Vec<(f64, f64, f64)>,
    basket_fault: Option<(f64, BasketFault)>,
    first_fix_after_s: f64,
    /// The real flag minus the surveyed one, m.
    flag_error: (f64, f64),
    gps_rng: ChaCha8Rng,
    compass_rng: ChaCha8Rng,
    grasp_rng: ChaCha8Rng,
    /// How far the canopy has dragged the CanSat.
    pub dragged_m: f64,
}

/// The longest a run is drawn for: events past it never happen.
const HORIZON_S: f64 = 7200.0;

impl FieldModel {
    pub fn new(s: &Scenario, seed: u64, zone: UtmZone) -> Self {
        let p = s.field;
        let c = p.compass;
        let mut convergence = 0.0;
        if c.grid_convergence {
            // Grid bearing of true North at the start: project a point a
            // little north of it.
            let a = s.start_lat_lon();
            let b = LatLon::new(a.lat + 0.01, a.lon);
            if let (Ok(pa), Ok(pb)) = (zone.to_point(a), zone.to_point(b)) {
                convergence = heading_to_bearing_deg(pa.heading_to(pb));
                if convergence > 180.0 {
                    convergence -= 360.0;
                }
            }
        }
        // A compass aligned to magnetic North reads the bearing from it:
        // grid bearing - (grid bearing of true North) - declination.
        let magnetic_offset_deg = -(convergence + c.declination_deg);
        let mut rng = field_stream(seed, FieldStream::Compass);
        let motor_sign = if uniform(&mut rng) < 0.5 { -1.0 } else { 1.0 };
        let resets = episodes(&mut rng, c.resets_per_hour, 1.0, HORIZON_S, |r| {
            (uniform(r), uniform(r))
        })
        .into_iter()
        .map(|e| {
            let (kind, v) = e.value;
            let reset = if kind < 0.5 {
                let size = 30.0 + 150.0 * v;
                Reset::Bias(if kind < 0.25 { size } else { -size })
            } else if kind < 0.75 {
                Reset::Frozen {
                    until: e.at + 20.0 + 70.0 * v,
                }
            } else {
                Reset::Garbage {
                    until: e.at + 10.0 + 30.0 * v,
                }
            };
            (e.at, reset)
        })
        .collect();
        let g = p.gps;
        let mut rng = field_stream(seed, FieldStream::GpsEvents);
        let multipath = episodes(
            &mut rng,
            g.multipath_per_hour,
            g.multipath_s,
            HORIZON_S,
            |r| (normal(r, g.multipath_m), normal(r, g.multipath_m)),
        );
        let outages = episodes(&mut rng, g.outages_per_hour, g.outage_s, HORIZON_S, |_| {
            (0.0, 0.0)
        });
        let mut sats = Vec::new();
        if g.quality_varies {
            let mut n: i32 = 8;
            let mut t = 0.0;
            while t < HORIZON_S {
                sats.push((t, n as u8));
                t += 20.0 + 40.0 * uniform(&mut rng);
                n = (n + [-1, 0, 1][(3.0 * uniform(&mut rng)) as usize % 3]).clamp(4, 11);
            }
        }
        let t = p.terrain;
        let mut rng = field_stream(seed, FieldStream::Terrain);
        let mut waves = Vec::new();
        if t.slope_deg > 0.0 && t.wavelength_m > 0.0 {
            // Three rolls; the steepest point of their sum is about the
            // sum of their steepest slopes, so each gets a third.
            for k in 0..3 {
                let dir = std::f64::consts::TAU * uniform(&mut rng);
                let lambda = t.wavelength_m * (0.6 + 0.3 * f64::from(k));
                let kmag = std::f64::consts::TAU / lambda;
                let amp = t.slope_deg.to_radians().tan() / 3.0 / kmag;
                let phase = std::f64::consts::TAU * uniform(&mut rng);
                waves.push((kmag * dir.cos(), kmag * dir.sin(), amp, phase));
            }
        }
        let l = p.light;
        let mut rng = field_stream(seed, FieldStream::Clouds);
        let mut clouds = Vec::new();
        if l.clouds > 0.0 && l.cloud_period_s > 0.0 {
            let mut at = 0.0;
            while at < HORIZON_S {
                at += -l.cloud_period_s * (1.0 - uniform(&mut rng)).ln();
                let half = 20.0 + 100.0 * uniform(&mut rng);
                let depth = l.clouds * (0.4 + 0.6 * uniform(&mut rng));
                clouds.push((at, half, depth));
            }
        }
        let b = p.basket;
        let mut rng = field_stream(seed, FieldStream::Basket);
        let basket_fault = (uniform(&mut rng) < b.fault_probability).then(|| {
            let at = 3600.0 * uniform(&mut rng);
            let kind = match (3.0 * uniform(&mut rng)) as u32 {
                0 => BasketFault::StuckOpen,
                1 => BasketFault::StuckClosed,
                _ => BasketFault::Dead,
            };
            (at, kind)
        });
        let mut rng = field_stream(seed, FieldStream::FirstFix);
        let first_fix_after_s = p.beacon.first_fix_s * between(&mut rng, 0.5, 1.5);
        let mut rng = field_stream(seed, FieldStream::Flag);
        let sigma = p.flag.survey_sigma_m;
        let flag_error = (normal(&mut rng, sigma), normal(&mut rng, sigma));
        Self {
            p,
            rover: s.rover,
            seed,
            magnetic_offset_deg,
            motor_sign,
            resets,
            multipath,
            outages,
            sats,
            waves,
            clouds,
            basket_fault,
            first_fix_after_s,
            flag_error,
            gps_rng: field_stream(seed, FieldStream::GpsNoise),
            compass_rng: field_stream(seed, FieldStream::CompassNoise),
            grasp_rng: field_stream(seed, FieldStream::Grasp),
            dragged_m: 0.0,
        }
    }

    /// The ground's slope at `p`: (dh/dx, dh/dy).
    pub fn gradient(&self, p: Point) -> (f64, f64) {
        self.waves
            .iter()
            .fold((0.0, 0.0), |(gx, gy), &(kx, ky, a, ph)| {
                let c = a * (kx * p.x + ky * p.y + ph).cos();
                (gx + c * kx, gy + c * ky)
            })
    }

    /// Pitch (nose up positive) and roll (right side down positive) of a
    /// rover at `p` facing `heading`, degrees.
    pub fn attitude_deg(&self, p: Point, heading: f64) -> (f64, f64) {
        let (gx, gy) = self.gradient(p);
        let (s, c) = heading.sin_cos();
        let along = gx * c + gy * s;
        let left = -gx * s + gy * c;
        (along.atan().to_degrees(), left.atan().to_degrees())
    }

    /// Fraction of the tracks' motion that becomes motion over the ground.
    pub fn traction(&self, p: Point, heading: f64) -> f64 {
        let t = self.p.terrain;
        if t.slip == 0.0 && t.slip_per_deg == 0.0 {
            return 1.0;
        }
        let (pitch, _) = self.attitude_deg(p, heading);
        // Softer and harder patches: the slip varies along the way.
        let patch = 1.0 + 0.5 * ((p.x / 37.0).sin() * (p.y / 53.0).cos());
        let slip = t.slip * patch + t.slip_per_deg * pitch.max(0.0);
        1.0 - slip.clamp(0.0, 0.6)
    }

    /// Motor current, A: idle draw, forward speed, turning (skid steering
    /// drags the tracks sideways) and climbing.
    fn motor_current_a(&self, speed: f64, turn_rate: f64, pitch_deg: f64) -> f64 {
        let v = (speed.abs() / self.rover.top_speed_mps).min(1.5);
        let w = (turn_rate.abs() / self.rover.max_turn_rate_dps.to_radians()).min(1.5);
        let climb = if speed > 0.0 { pitch_deg.max(0.0) } else { 0.0 };
        1.0 + 6.0 * v + 5.0 * w + 1.5 * climb
    }

    /// The offset on top of the grid bearing the compass reads at `t`:
    /// declination, convergence, tilt, motor interference and reset biases.
    pub fn compass_offset_deg(
        &self,
        t: f64,
        position: Point,
        heading: f64,
        speed: f64,
        turn_rate: f64,
    ) -> f64 {
        let c = self.p.compass;
        let mut off = self.magnetic_offset_deg;
        if c.tilt_deg_per_deg > 0.0 || c.motor_deg_per_amp > 0.0 {
            let (pitch, roll) = self.attitude_deg(position, heading);
            off += c.tilt_deg_per_deg * roll;
            off += self.motor_sign
                * c.motor_deg_per_amp
                * self.motor_current_a(speed, turn_rate, pitch);
        }
        for (at, r) in &self.resets {
            if let Reset::Bias(b) = r {
                if t >= *at {
                    off += b;
                }
            }
        }
        off
    }

    /// Whether a reset has frozen the compass at `t`.
    pub fn compass_frozen(&self, t: f64) -> bool {
        self.resets
            .iter()
            .any(|(at, r)| matches!(r, Reset::Frozen { until } if t >= *at && t < *until))
    }

    /// A random bearing when a reset makes the compass talk garbage at `t`.
    pub fn compass_garbage(&mut self, t: f64) -> Option<f64> {
        let garbage = self
            .resets
            .iter()
            .any(|(at, r)| matches!(r, Reset::Garbage { until } if t >= *at && t < *until));
        garbage.then(|| 360.0 * uniform(&mut self.compass_rng))
    }

    /// Times and kinds of the compass resets drawn for this run (for tests
    /// and the campaign's notes).
    pub fn reset_times(&self) -> Vec<f64> {
        self.resets.iter().map(|r| r.0).collect()
    }

    /// Satellites and HDOP at `t`, when the quality varies.
    pub fn gps_quality(&self, t: f64) -> Option<(u8, f64)> {
        let n = self.sats.iter().take_while(|s| s.0 <= t).last()?.1;
        // A rough fit of HDOP against visible satellites for an open sky.
        Some((n, 8.0 / f64::from(n).max(1.0)))
    }

    /// The error on top of the receiver's own at `t`: multipath jumps and
    /// extra noise when few satellites are in view.
    pub fn gps_offset(&mut self, t: f64, noise_sigma_m: f64) -> (f64, f64) {
        let mut off = (0.0, 0.0);
        for e in self.multipath.iter().filter(|e| e.active(t)) {
            off.0 += e.value.0;
            off.1 += e.value.1;
        }
        if let Some((_, hdop)) = self.gps_quality(t) {
            let extra = noise_sigma_m * (hdop / 1.2 - 1.0).max(0.0);
            off.0 += normal(&mut self.gps_rng, extra);
            off.1 += normal(&mut self.gps_rng, extra);
        }
        off
    }

    /// Whether the receiver has no fix at `t`.
    pub fn gps_outage(&self, t: f64) -> bool {
        self.outages.iter().any(|e| e.active(t))
    }

    /// Whether the CanSat's own GPS has its first fix `since_release_s`
    /// after the release.
    pub fn beacon_ready(&self, since_release_s: f64) -> bool {
        since_release_s >= self.first_fix_after_s
    }

    /// The sun at `t` and the frame's brightness factor (clouds).
    pub fn light_at(&self, base: LightingParams, t: f64) -> (LightingParams, f64) {
        let l = self.p.light;
        let mut out = base;
        out.sun_elevation_deg =
            (base.sun_elevation_deg + l.sun_elevation_dph * t / 3600.0).clamp(-10.0, 90.0);
        out.sun_azimuth_deg =
            (base.sun_azimuth_deg + l.sun_azimuth_dph * t / 3600.0).rem_euclid(360.0);
        let mut dim: f64 = 0.0;
        for &(mid, half, depth) in &self.clouds {
            let x = (t - mid).abs() / half;
            if x < 1.0 {
                // A smooth cloud edge.
                dim = dim.max(depth * 0.5 * (1.0 + (std::f64::consts::PI * x).cos()));
            }
        }
        (out, 1.0 - dim)
    }

    /// The sun of the pre-run calibration.
    pub fn calibration_light(&self, base: LightingParams) -> LightingParams {
        let l = self.p.light;
        let h = l.calibration_hours_before;
        let mut out = base;
        out.sun_elevation_deg =
            (base.sun_elevation_deg - l.sun_elevation_dph * h).clamp(-10.0, 90.0);
        out.sun_azimuth_deg = (base.sun_azimuth_deg - l.sun_azimuth_dph * h).rem_euclid(360.0);
        out
    }

    /// Whether a grab within reach closes on the can: `aim` is the can's
    /// angle off the arm's axis over the arm's half-angle (0..1).
    pub fn grasp_holds(&mut self, aim: f64, wind_mps: f64) -> bool {
        let p = self.p.pickup;
        if p.grasp_base == 0.0 {
            return true;
        }
        let chance = p.grasp_base * (1.0 - 0.5 * aim * aim) - p.grasp_wind_per_mps * wind_mps;
        uniform(&mut self.grasp_rng) < chance
    }

    /// How far the canopy drags a landed CanSat in `dt` under `wind`.
    pub fn drag(&mut self, wind: (f64, f64), dt: f64) -> Option<(f64, f64)> {
        let p = self.p.pickup;
        let speed = wind.0.hypot(wind.1);
        if p.drag_above_mps <= 0.0 || speed <= p.drag_above_mps || self.dragged_m >= p.drag_max_m {
            return None;
        }
        let d = (p.drag_mps_per_mps * (speed - p.drag_above_mps) * dt)
            .min(p.drag_max_m - self.dragged_m);
        self.dragged_m += d;
        Some((wind.0 / speed * d, wind.1 / speed * d))
    }

    /// What the basket sensor reads at `now` with the CanSat `aboard`.
    pub fn basket_read(&self, now: f64, aboard: bool) -> Result<bool, DeviceError> {
        let mut value = aboard;
        if let Some((at, kind)) = self.basket_fault.filter(|f| now >= f.0) {
            match kind {
                BasketFault::StuckOpen => value = false,
                BasketFault::StuckClosed => value = true,
                BasketFault::Dead => {
                    return Err(DeviceError::new(
                        "basket",
                        DeviceErrorKind::Io,
                        format!("simulated fault: basket sensor line dead since {at:.0} s"),
                    ))
                }
            }
        }
        let flicker = self.p.basket.flicker;
        if flicker > 0.0 {
            // Time-slot hash: the same slot bounces for every reader.
            let slot = (now * 10.0).floor() as u64;
            if hash_unit(self.seed, slot) < flicker {
                value = !value;
            }
        }
        Ok(value)
    }

    /// The basket failure drawn for this run, if any.
    pub fn basket_fault(&self) -> Option<(f64, BasketFault)> {
        self.basket_fault
    }

    /// Where the flag really stands, given where the team surveyed it.
    pub fn true_flag(&self, surveyed: Point) -> Point {
        Point::new(
            surveyed.x + self.flag_error.0,
            surveyed.y + self.flag_error.1,
        )
    }

    /// Whether the terrain moves the rover differently from its tracks.
    pub fn has_terrain(&self) -> bool {
        !self.waves.is_empty() || self.p.terrain.slip > 0.0 || self.p.terrain.slip_per_deg > 0.0
    }
}

/// A uniform number in [0, 1) from (seed, slot): splitmix64.
fn hash_unit(seed: u64, slot: u64) -> f64 {
    let mut z = seed ^ slot.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// How far off the arm's axis a can at `can` lies: its angle off the
/// heading over the arm's half-angle, 0 (dead ahead) to 1.
pub fn aim_fraction(rover: Point, heading: f64, can: Point, half_angle_deg: f64) -> f64 {
    if rover.distance(can) < 1e-6 {
        return 0.0;
    }
    (wrap_angle(rover.heading_to(can) - heading).abs() / half_angle_deg.to_radians()).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::DriveCommand;
    use crate::geo::wrap_angle;
    use crate::sim::test_support::{white_lake, zone};
    use crate::sim::SimWorld;
    use std::path::Path;

    fn white_lake_field() -> Scenario {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/white_lake_field.toml");
        Scenario::load(&path).expect("white_lake_field.toml loads")
    }

    #[test]
    fn nominal_scenarios_come_back_as_written() {
        let s = white_lake();
        assert!(!s.field.any());
        for seed in [1, 2, 99] {
            assert_eq!(drawn_for_seed(&s, seed, zone()), s);
        }
    }

    #[test]
    fn the_field_profile_draws_per_seed_once() {
        let s = white_lake_field();
        assert!(s.field.any());
        let a = drawn_for_seed(&s, 1, zone());
        let b = drawn_for_seed(&s, 2, zone());
        assert_ne!(a.wind, b.wind);
        assert_ne!(a.lighting, b.lighting);
        assert_ne!(a.camera.tilt_deg, b.camera.tilt_deg);
        assert!((a.camera.tilt_deg - 15.0).abs() <= 2.0);
        assert!((1.0..=6.0).contains(&a.wind.speed_mps));
        // Drawing again changes nothing: the draws are in the scenario now.
        assert_eq!(drawn_for_seed(&a, 1, zone()), a);
        assert_eq!(drawn_for_seed(&s, 1, zone()), a);
    }

    #[test]
    fn keeping_the_landing_moves_the_release_with_the_wind() {
        let s = white_lake_field();
        let landing = |sc: &Scenario| {
            let r = zone().to_point(sc.release_lat_lon()).expect("release");
            let fall = sc.cansat.release_alt_agl_m / sc.cansat.descent_mps;
            r.offset(
                bearing_deg_to_heading(sc.wind.from_deg + 180.0),
                sc.wind.speed_mps * fall,
            )
        };
        let nominal = landing(&s);
        for seed in 1..=5 {
            let d = drawn_for_seed(&s, seed, zone());
            assert!(landing(&d).distance(nominal) < 1.0, "seed {seed}");
        }
    }

    fn compass_error_deg(s: &Scenario, seconds: usize) -> Vec<f64> {
        let w = SimWorld::new(s, 1, zone());
        let mut compass = w.open_compass();
        let truth = heading_to_bearing_deg(w.truth().heading);
        (0..seconds * 10)
            .filter_map(|k| compass.read(k as f64 * 0.1).expect("compass ok"))
            .map(|r| wrap_angle((r.value.bearing_deg - truth).to_radians()).to_degrees())
            .collect()
    }

    #[test]
    fn declination_and_grid_convergence_turn_the_compass() {
        let mut s = white_lake();
        s.compass.noise_sigma_deg = 0.0;
        s.field.compass.declination_deg = 13.0;
        let e = compass_error_deg(&s, 2);
        assert!(e.iter().all(|x| (x + 13.0).abs() < 1e-6), "{e:?}");
        s.field.compass.grid_convergence = true;
        let e = compass_error_deg(&s, 2);
        // West of zone 11's central meridian true North lies east of grid
        // North by about 1.9 degrees at 39.8 N.
        let conv = -e[0] - 13.0;
        assert!((1.7..2.1).contains(&conv), "convergence {conv}");
    }

    #[test]
    fn compass_resets_bias_freeze_or_scramble_it() {
        let mut s = white_lake();
        s.compass.noise_sigma_deg = 0.0;
        s.field.compass.resets_per_hour = 200.0;
        let e = compass_error_deg(&s, 120);
        let model = FieldModel::new(&s, 1, zone());
        assert!(!model.reset_times().is_empty());
        // Clean at first, then a reset shows.
        let first = model.reset_times()[0];
        assert!(e[..((first * 10.0) as usize).saturating_sub(1)]
            .iter()
            .all(|x| x.abs() < 1e-6));
        assert!(e.iter().any(|x| x.abs() > 20.0), "no reset visible");
    }

    #[test]
    fn gps_outages_leave_gaps_and_the_sky_changes() {
        let mut s = white_lake();
        s.field.gps.outages_per_hour = 60.0;
        s.field.gps.outage_s = 10.0;
        s.field.gps.quality_varies = true;
        let w = SimWorld::new(&s, 3, zone());
        let mut gps = w.open_gps();
        let fixes: Vec<_> = (0..36_000)
            .filter_map(|k| gps.read(k as f64 * 0.1).expect("gps ok"))
            .collect();
        // 2 Hz for an hour is 7201 fixes; about a sixth are lost.
        assert!((5000..7100).contains(&fixes.len()), "{} fixes", fixes.len());
        let longest_gap = fixes
            .windows(2)
            .map(|p| p[1].stamp - p[0].stamp)
            .fold(0.0, f64::max);
        assert!(longest_gap > 5.0, "gap {longest_gap}");
        let sats: std::collections::BTreeSet<u8> = fixes.iter().map(|f| f.value.sats).collect();
        assert!(
            sats.len() >= 3 && sats.iter().all(|n| (4..=11).contains(n)),
            "{sats:?}"
        );
        assert!(fixes
            .iter()
            .all(|f| (f.value.hdop - 8.0 / f64::from(f.value.sats)).abs() < 1e-9));
    }

    #[test]
    fn slip_shortens_the_way_over_the_ground() {
        let drive = |s: &Scenario| {
            let w = SimWorld::new(s, 1, zone());
            let mut d = w.open_drive();
            for k in 0..600 {
                d.command(
                    DriveCommand {
                        speed: 1.0,
                        turn: 0.0,
                    },
                    k as f64 * 0.1,
                )
                .expect("drive ok");
            }
            w.step_to(60.0);
            let path = w.rover_path();
            path[0].distance(w.truth().rover)
        };
        let flat = drive(&white_lake());
        let mut s = white_lake();
        s.field.terrain.slip = 0.1;
        let slipping = drive(&s);
        let ratio = slipping / flat;
        assert!((0.84..0.96).contains(&ratio), "ratio {ratio}");
    }

    #[test]
    fn the_cansat_gps_needs_a_first_fix() {
        let mut s = white_lake();
        s.field.beacon.first_fix_s = 100.0;
        let w = SimWorld::new(&s, 1, zone());
        let mut beacon = w.open_beacon();
        let first = (0..400)
            .find(|k| beacon.read(f64::from(*k)).expect("ok").is_some())
            .expect("heard eventually");
        assert!((50..=160).contains(&first), "first report at {first} s");
    }

    #[test]
    fn a_failed_basket_sensor_lies_or_dies() {
        let mut s = white_lake();
        s.field.basket.fault_probability = 1.0;
        let mut kinds = std::collections::BTreeSet::new();
        for seed in 1..40 {
            let m = FieldModel::new(&s, seed, zone());
            let (at, kind) = m.basket_fault().expect("always fails");
            let after = m.basket_read(at + 1.0, true);
            match kind {
                BasketFault::StuckOpen => assert!(!after.expect("reads")),
                BasketFault::StuckClosed => assert!(m.basket_read(at + 1.0, false).expect("reads")),
                BasketFault::Dead => assert!(after.is_err()),
            }
            assert_eq!(m.basket_read(at - 1.0, true).ok(), Some(true));
            kinds.insert(format!("{kind:?}"));
        }
        assert_eq!(kinds.len(), 3);
    }

    #[test]
    fn the_grip_fails_more_off_axis_and_in_wind() {
        let mut s = white_lake();
        s.field.pickup.grasp_base = 0.95;
        s.field.pickup.grasp_wind_per_mps = 0.05;
        let mut m = FieldModel::new(&s, 1, zone());
        let rate = |m: &mut FieldModel, aim, wind| {
            (0..4000).filter(|_| m.grasp_holds(aim, wind)).count() as f64 / 4000.0
        };
        let centred = rate(&mut m, 0.0, 0.0);
        let off = rate(&mut m, 1.0, 0.0);
        let windy = rate(&mut m, 0.0, 8.0);
        assert!((centred - 0.95).abs() < 0.02, "{centred}");
        assert!((off - 0.475).abs() < 0.03, "{off}");
        assert!((windy - 0.55).abs() < 0.03, "{windy}");
    }

    #[test]
    fn out_of_range_field_values_are_named() {
        let mut s = white_lake();
        s.field.compass.declination_deg = 400.0;
        assert_eq!(
            s.field.check().expect_err("refused").0,
            "field.compass.declination_deg"
        );
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/white_lake_field.toml"),
        )
        .expect("reads");
        let bad = text.replace("tilt_error_deg = 2.0", "tilt_error_deg = 20.0");
        let e = Scenario::from_toml(&bad, "x.toml").expect_err("refused");
        assert_eq!(e.field(), Some("field.camera.tilt_error_deg"));
        let typo = text.replace("tilt_error_deg = 2.0", "tilt_eror_deg = 2.0");
        assert!(Scenario::from_toml(&typo, "x.toml").is_err());
    }
}
