//! The scenario's device models: the rover's drive, the GPS, compass,
//! beacon, sonar, arm and camera, and the light the camera sees.

use serde::{Deserialize, Serialize};

/// Skid-steer rover dynamics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RoverParams {
    pub top_speed_mps: f64,
    pub max_turn_rate_dps: f64,
    pub max_accel_mps2: f64,
    pub max_turn_accel_dps2: f64,
    pub track_width_m: f64,
    /// Radius of the rover's footprint, for collisions with obstacles.
    pub body_radius_m: f64,
    /// Seconds without a drive command after which the motor controller stops.
    pub watchdog_s: f64,
}

impl Default for RoverParams {
    fn default() -> Self {
        Self {
            top_speed_mps: 4.5,
            max_turn_rate_dps: 90.0,
            max_accel_mps2: 1.5,
            max_turn_accel_dps2: 360.0,
            track_width_m: 0.6,
            body_radius_m: 0.4,
            watchdog_s: 1.0,
        }
    }
}

/// The rover's GPS receiver: white noise plus a slowly wandering bias
/// (first-order Gauss-Markov), as a consumer receiver without DGPS behaves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GpsParams {
    pub rate_hz: f64,
    pub noise_sigma_m: f64,
    pub bias_sigma_m: f64,
    pub bias_tau_s: f64,
}

impl Default for GpsParams {
    fn default() -> Self {
        Self {
            rate_hz: 2.0,
            noise_sigma_m: 2.5,
            bias_sigma_m: 1.0,
            bias_tau_s: 300.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CompassParams {
    pub rate_hz: f64,
    pub noise_sigma_deg: f64,
    /// A fixed offset (a badly calibrated or reset compass).
    pub bias_deg: f64,
}

impl Default for CompassParams {
    fn default() -> Self {
        Self {
            rate_hz: 10.0,
            noise_sigma_deg: 2.0,
            bias_deg: 0.0,
        }
    }
}

/// The CanSat's radio: its GPS position relayed to the rover.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BeaconParams {
    pub rate_hz: f64,
    /// Fraction of packets lost even within range.
    pub loss: f64,
    /// Radio range with the CanSat on the ground (thesis 4.1: a few hundred metres).
    pub ground_range_m: f64,
    /// Extra range per metre of CanSat altitude above ground.
    pub range_per_alt_m: f64,
    /// Noise of the CanSat's own GPS, per axis.
    pub noise_sigma_m: f64,
}

impl Default for BeaconParams {
    fn default() -> Self {
        Self {
            rate_hz: 1.0,
            loss: 0.25,
            ground_range_m: 300.0,
            range_per_alt_m: 40.0,
            noise_sigma_m: 1.5,
        }
    }
}

/// A fan of ultrasonic transducers centred on the rover's heading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SonarParams {
    pub transducers: u32,
    /// Angle between neighbouring transducers' axes.
    pub spacing_deg: f64,
    /// Width of each transducer's beam.
    pub arc_deg: f64,
    pub max_range_m: f64,
    pub rate_hz: f64,
    pub noise_sigma_m: f64,
}

impl Default for SonarParams {
    fn default() -> Self {
        Self {
            transducers: 8,
            spacing_deg: 15.0,
            arc_deg: 15.0,
            max_range_m: 6.0,
            rate_hz: 10.0,
            noise_sigma_m: 0.02,
        }
    }
}

/// The one-degree-of-freedom pickup arm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArmParams {
    pub move_time_s: f64,
    /// Furthest the CanSat may be from the rover's centre to be grabbed.
    pub reach_m: f64,
    /// Half-angle of the cone in front of the rover the CanSat must be in.
    pub front_half_angle_deg: f64,
    /// Whether the arm starts down (thesis 3.2.2.1: it may start up, down or unknown).
    pub starts_down: bool,
}

impl Default for ArmParams {
    fn default() -> Self {
        Self {
            move_time_s: 1.5,
            reach_m: 0.8,
            front_half_angle_deg: 30.0,
            starts_down: false,
        }
    }
}

/// The rover's camera: a pinhole looking forward, tilted down, with the
/// sample patch of parachute fabric on a rigid mount in the lower-right
/// corner of its view (thesis 3.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraParams {
    pub width: u32,
    pub height: u32,
    /// Horizontal field of view; pixels are square, so the vertical one follows.
    pub hfov_deg: f64,
    pub fps: f64,
    /// Height of the lens above the lake bed.
    pub mount_height_m: f64,
    /// Downward tilt of the optical axis (negative looks up).
    pub tilt_deg: f64,
    /// Sensor noise, standard deviation in 8-bit counts.
    pub noise_sigma: f64,
    /// Fixed gain: the camera has no auto-exposure, so the light shows.
    pub exposure: f64,
    /// The sample patch in image pixels: [left, top, right, bottom), half-open.
    pub patch_rect: [u32; 4],
}

impl Default for CameraParams {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            hfov_deg: 60.0,
            fps: 10.0,
            mount_height_m: 0.9,
            tilt_deg: 15.0,
            noise_sigma: 3.0,
            exposure: 1.0,
            patch_rect: [560, 400, 620, 460],
        }
    }
}

/// Where the sun is. Low sun is dimmer, warmer and more directional.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LightingParams {
    /// Degrees above the horizon; below 0 only the sky lights the lake bed.
    pub sun_elevation_deg: f64,
    /// Compass bearing of the sun, degrees clockwise from North.
    pub sun_azimuth_deg: f64,
}

impl Default for LightingParams {
    fn default() -> Self {
        // Late morning at White Lake in summer.
        Self {
            sun_elevation_deg: 55.0,
            sun_azimuth_deg: 140.0,
        }
    }
}

/// When the wind-blown arm hangs in front of the lens (thesis 4.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmInView {
    Always,
    #[default]
    Never,
    /// When the wind (mean plus gust) is at least `arm_wind_threshold_mps`.
    Wind,
}

/// Which image edge the arm enters from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImageEdge {
    #[default]
    Top,
    Bottom,
}

/// The ways blob tracking failed in the field (thesis 4.2), as switches.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraOptions {
    /// The sample patch lies in shadow (of the rover's mast, out of view):
    /// only skylight reaches it, so it looks darker and bluer.
    pub patch_shadow: bool,
    /// An orange-ish patch on the distant hills, above the horizon.
    pub hill_blob: bool,
    /// Compass bearing of the hill blob from anywhere on the lake bed.
    pub hill_blob_bearing_deg: f64,
    /// Degrees the blob sits above (negative: below) its nominal place,
    /// whose lowest point is a pixel above the horizon.
    pub hill_blob_raise_deg: f64,
    pub arm_in_view: ArmInView,
    pub arm_wind_threshold_mps: f64,
    pub arm_edge: ImageEdge,
    /// Distance from the CanSat to the centre of the canopy heap (0 = the
    /// CanSat lies under it, as in the thesis's tests).
    pub chute_offset_m: f64,
    /// Compass bearing from the CanSat to the canopy's centre.
    pub chute_offset_bearing_deg: f64,
}

impl Default for CameraOptions {
    fn default() -> Self {
        Self {
            patch_shadow: false,
            hill_blob: false,
            hill_blob_bearing_deg: 0.0,
            hill_blob_raise_deg: 0.0,
            arm_in_view: ArmInView::Never,
            arm_wind_threshold_mps: 6.0,
            arm_edge: ImageEdge::Top,
            chute_offset_m: 0.0,
            chute_offset_bearing_deg: 70.0,
        }
    }
}
