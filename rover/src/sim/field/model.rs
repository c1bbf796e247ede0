//! `FieldModel`: what the field profile changes while a run goes on, asked
//! by the world as it steps (compass, GPS, terrain, weather and light,
//! grasp, canopy, basket faults, the CanSat's first fix).

use super::params::*;
use crate::devices::{DeviceError, DeviceErrorKind};
use crate::geo::{heading_to_bearing_deg, wrap_angle, LatLon, Point, UtmZone};
use crate::sim::rng::{field_stream, normal, uniform, FieldStream};
use crate::sim::scenario::{LightingParams, RoverParams, Scenario};
use rand_chacha::ChaCha8Rng;

/// One random episode: from `at` for `len` seconds, with a value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Episode {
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
pub(super) fn episodes(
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
pub(super) enum Reset {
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
    /// The bearing the rover really faces at the start minus the surveyed
    /// one, degrees.
    start_bearing_error_deg: f64,
    gps_rng: ChaCha8Rng,
    compass_rng: ChaCha8Rng,
    grasp_rng: ChaCha8Rng,
    /// How far the canopy has dragged the CanSat.
    pub dragged_m: f64,
}

/// The longest a run is drawn for: events past it never happen.
pub(super) const HORIZON_S: f64 = 7200.0;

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
        let mut rng = field_stream(seed, FieldStream::Start);
        let start_bearing_error_deg = normal(&mut rng, p.start.bearing_sigma_deg);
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
            start_bearing_error_deg,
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

    /// The bearing the rover really faces at the start, given the one the
    /// team surveyed, degrees.
    pub fn true_start_bearing_deg(&self, surveyed: f64) -> f64 {
        surveyed + self.start_bearing_error_deg
    }

    /// Whether the terrain moves the rover differently from its tracks.
    pub fn has_terrain(&self) -> bool {
        !self.waves.is_empty() || self.p.terrain.slip > 0.0 || self.p.terrain.slip_per_deg > 0.0
    }
}

/// A uniform number in [0, 1) from (seed, slot): splitmix64.
pub(super) fn hash_unit(seed: u64, slot: u64) -> f64 {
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
