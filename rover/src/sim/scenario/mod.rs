//! Scenario files: the simulated world a mission runs in (start, flag,
//! CanSat drop, wind, device models, obstacles, faults), parsed from TOML and
//! validated. Field-by-field documentation lives in `scenarios/README.md`.
//!
//! Every section but `[start]`, `[flag]` and `[cansat]` has defaults, and so
//! has every field inside a defaulted section. Unknown fields are refused so
//! that a typo does not silently fall back to a default.

mod device_models;
mod errors;
mod faults;

pub use device_models::*;
pub use errors::ScenarioError;
use errors::{line_and_column, Validator};
pub use faults::*;

use crate::geo::LatLon;
use crate::sim::field::FieldParams;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A parsed and validated scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    /// The seed a run uses when none is given on the command line.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Mission map (no-go zones); resolved relative to the scenario file.
    #[serde(default)]
    pub map: Option<PathBuf>,
    #[serde(default = "default_time_limit")]
    pub time_limit_s: f64,
    /// Ground altitude above mean sea level; the lake bed is flat.
    #[serde(default)]
    pub ground_alt_m: f64,
    pub start: StartParams,
    pub flag: FlagParams,
    pub cansat: CansatParams,
    #[serde(default)]
    pub wind: WindParams,
    #[serde(default)]
    pub rover: RoverParams,
    #[serde(default)]
    pub gps: GpsParams,
    #[serde(default)]
    pub compass: CompassParams,
    #[serde(default)]
    pub beacon: BeaconParams,
    #[serde(default)]
    pub sonar: SonarParams,
    #[serde(default)]
    pub arm: ArmParams,
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    #[serde(default)]
    pub faults: Vec<Fault>,
    #[serde(default)]
    pub camera: CameraParams,
    #[serde(default)]
    pub lighting: LightingParams,
    #[serde(default)]
    pub camera_options: CameraOptions,
    /// The CanSat falling out of the basket (thesis 4.2: a loose grip).
    #[serde(default)]
    pub drop: DropParams,
    /// The field profile's realism (`field.rs`); all off by default.
    #[serde(default)]
    pub field: FieldParams,
}

/// When the world takes the CanSat back: it falls out of the basket this
/// long after each pickup, at most `times` times.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct DropParams {
    /// Seconds after a pickup; none = it never falls.
    pub after_pickup_s: Option<f64>,
    pub times: u32,
}

fn default_seed() -> u64 {
    1
}

fn default_time_limit() -> f64 {
    3600.0
}

/// Where the rover starts and which way it faces.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartParams {
    pub lat: f64,
    pub lon: f64,
    /// Map bearing the rover faces, degrees, 0 = North, clockwise.
    #[serde(default)]
    pub bearing_deg: f64,
    /// The team surveyed `bearing_deg` and tells the rover
    /// (`comeback run --start-bearing`): the controller checks its compass
    /// against it before leaving. In the field profile the rover really
    /// faces off it by `field.start.bearing_sigma_deg`.
    #[serde(default)]
    pub bearing_surveyed: bool,
}

/// The flag the rover brings the CanSat back to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlagParams {
    pub lat: f64,
    pub lon: f64,
}

/// The CanSat's drop: where and how high it leaves the rocket, how fast its
/// parachute brings it down.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CansatParams {
    pub release_lat: f64,
    pub release_lon: f64,
    #[serde(default = "CansatParams::default_alt")]
    pub release_alt_agl_m: f64,
    /// Mission time of the release (the rocket's apogee).
    #[serde(default)]
    pub release_at_s: f64,
    #[serde(default = "CansatParams::default_descent")]
    pub descent_mps: f64,
    /// Run-to-run spread of the descent rate, as a fraction (1 sigma): no
    /// two parachutes open quite the same.
    #[serde(default = "CansatParams::default_descent_sigma")]
    pub descent_sigma: f64,
}

impl CansatParams {
    fn default_alt() -> f64 {
        3000.0
    }
    fn default_descent() -> f64 {
        5.0
    }
    fn default_descent_sigma() -> f64 {
        0.03
    }
}

/// Mean wind plus Ornstein-Uhlenbeck gusts on each axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WindParams {
    pub speed_mps: f64,
    /// Direction the wind blows FROM (meteorological), degrees clockwise from North.
    pub from_deg: f64,
    pub gust_sigma_mps: f64,
    pub gust_tau_s: f64,
}

impl Default for WindParams {
    fn default() -> Self {
        Self {
            speed_mps: 3.0,
            from_deg: 250.0,
            gust_sigma_mps: 0.5,
            gust_tau_s: 60.0,
        }
    }
}

impl Scenario {
    /// Reads, parses and validates a scenario file. A relative `map` path is
    /// resolved against the file's directory.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            file: path.display().to_string(),
            source,
        })?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// Parses and validates scenario text. `source` names it in errors and,
    /// when it is a path, is the base a relative `map` is resolved against.
    pub fn from_toml(text: &str, source: &str) -> Result<Scenario, ScenarioError> {
        let mut scenario: Scenario = toml::from_str(text).map_err(|e| {
            let (line, column) = e
                .span()
                .map(|s| line_and_column(text, s.start))
                .unwrap_or((1, 1));
            let snippet = text.lines().nth(line - 1).unwrap_or("").trim();
            let mut message = e.message().trim().to_string();
            if !snippet.is_empty() {
                message.push_str(&format!(" (at `{snippet}`)"));
            }
            ScenarioError::Parse {
                file: source.to_string(),
                line,
                column,
                message,
            }
        })?;
        if let Some(map) = &scenario.map {
            if map.is_relative() {
                let base = Path::new(source).parent().unwrap_or(Path::new(""));
                scenario.map = Some(base.join(map));
            }
        }
        scenario.validate(source)?;
        tracing::debug!(target: "sim", scenario = %scenario.name, source, "scenario loaded");
        Ok(scenario)
    }

    /// Checks every value against the range it makes physical sense in.
    pub fn validate(&self, source: &str) -> Result<(), ScenarioError> {
        let mut v = Validator {
            file: source,
            error: None,
        };
        if self.name.trim().is_empty() {
            v.fail("name", "must not be empty".into());
        }
        v.range("time_limit_s", self.time_limit_s, 1.0, 86_400.0);
        v.range("ground_alt_m", self.ground_alt_m, -500.0, 9000.0);
        v.lat_lon("start", self.start.lat, self.start.lon);
        v.range("start.bearing_deg", self.start.bearing_deg, -360.0, 360.0);
        v.lat_lon("flag", self.flag.lat, self.flag.lon);

        let c = &self.cansat;
        v.lat_lon_named(
            "cansat.release_lat",
            "cansat.release_lon",
            c.release_lat,
            c.release_lon,
        );
        v.range(
            "cansat.release_alt_agl_m",
            c.release_alt_agl_m,
            0.0,
            20_000.0,
        );
        v.range("cansat.release_at_s", c.release_at_s, 0.0, 86_400.0);
        v.range("cansat.descent_mps", c.descent_mps, 0.5, 50.0);
        v.range("cansat.descent_sigma", c.descent_sigma, 0.0, 0.3);
        if let Some(after) = self.drop.after_pickup_s {
            v.range("drop.after_pickup_s", after, 0.0, 86_400.0);
            if self.drop.times == 0 {
                v.fail(
                    "drop.times",
                    "must be at least 1 when drop.after_pickup_s is set".into(),
                );
            }
        }

        let w = &self.wind;
        v.range("wind.speed_mps", w.speed_mps, 0.0, 40.0);
        v.range("wind.from_deg", w.from_deg, -360.0, 360.0);
        v.range("wind.gust_sigma_mps", w.gust_sigma_mps, 0.0, 20.0);
        v.range("wind.gust_tau_s", w.gust_tau_s, 0.1, 3600.0);

        let r = &self.rover;
        v.range("rover.top_speed_mps", r.top_speed_mps, 0.1, 20.0);
        v.range("rover.max_turn_rate_dps", r.max_turn_rate_dps, 1.0, 720.0);
        v.range("rover.max_accel_mps2", r.max_accel_mps2, 0.05, 20.0);
        v.range(
            "rover.max_turn_accel_dps2",
            r.max_turn_accel_dps2,
            1.0,
            5000.0,
        );
        v.range("rover.track_width_m", r.track_width_m, 0.1, 5.0);
        v.range("rover.body_radius_m", r.body_radius_m, 0.0, 5.0);
        v.range("rover.watchdog_s", r.watchdog_s, 0.05, 60.0);

        let g = &self.gps;
        v.range("gps.rate_hz", g.rate_hz, 1.0, 5.0);
        v.range("gps.noise_sigma_m", g.noise_sigma_m, 0.0, 100.0);
        v.range("gps.bias_sigma_m", g.bias_sigma_m, 0.0, 100.0);
        v.range("gps.bias_tau_s", g.bias_tau_s, 1.0, 100_000.0);

        let m = &self.compass;
        v.range("compass.rate_hz", m.rate_hz, 0.5, 50.0);
        v.range("compass.noise_sigma_deg", m.noise_sigma_deg, 0.0, 90.0);
        v.range("compass.bias_deg", m.bias_deg, -360.0, 360.0);

        let b = &self.beacon;
        v.range("beacon.rate_hz", b.rate_hz, 0.1, 10.0);
        v.range("beacon.loss", b.loss, 0.0, 1.0);
        v.range("beacon.ground_range_m", b.ground_range_m, 0.0, 100_000.0);
        v.range("beacon.range_per_alt_m", b.range_per_alt_m, 0.0, 1000.0);
        v.range("beacon.noise_sigma_m", b.noise_sigma_m, 0.0, 100.0);

        let s = &self.sonar;
        if !(1..=64).contains(&s.transducers) {
            v.fail(
                "sonar.transducers",
                format!("{} is out of range 1..=64", s.transducers),
            );
        }
        v.range("sonar.spacing_deg", s.spacing_deg, 0.0, 180.0);
        v.range("sonar.arc_deg", s.arc_deg, 0.1, 180.0);
        v.range("sonar.max_range_m", s.max_range_m, 0.1, 100.0);
        v.range("sonar.rate_hz", s.rate_hz, 0.5, 50.0);
        v.range("sonar.noise_sigma_m", s.noise_sigma_m, 0.0, 5.0);

        let a = &self.arm;
        v.range("arm.move_time_s", a.move_time_s, 0.05, 60.0);
        v.range("arm.reach_m", a.reach_m, 0.05, 10.0);
        v.range(
            "arm.front_half_angle_deg",
            a.front_half_angle_deg,
            1.0,
            180.0,
        );

        for (i, o) in self.obstacles.iter().enumerate() {
            v.lat_lon(&format!("obstacles[{i}]"), o.lat, o.lon);
            v.range(&format!("obstacles[{i}].radius_m"), o.radius_m, 0.01, 100.0);
        }
        for (i, f) in self.faults.iter().enumerate() {
            v.fault(i, f);
        }
        v.camera(&self.camera);
        let l = &self.lighting;
        v.range(
            "lighting.sun_elevation_deg",
            l.sun_elevation_deg,
            -10.0,
            90.0,
        );
        v.range("lighting.sun_azimuth_deg", l.sun_azimuth_deg, 0.0, 360.0);
        let o = &self.camera_options;
        v.range(
            "camera_options.hill_blob_bearing_deg",
            o.hill_blob_bearing_deg,
            0.0,
            360.0,
        );
        v.range(
            "camera_options.arm_wind_threshold_mps",
            o.arm_wind_threshold_mps,
            0.0,
            40.0,
        );
        v.range("camera_options.chute_offset_m", o.chute_offset_m, 0.0, 5.0);
        v.range(
            "camera_options.hill_blob_raise_deg",
            o.hill_blob_raise_deg,
            -10.0,
            10.0,
        );
        if let Err((field, message)) = self.field.check() {
            v.fail(&field, message);
        }
        v.range(
            "camera_options.chute_offset_bearing_deg",
            o.chute_offset_bearing_deg,
            0.0,
            360.0,
        );
        match v.error {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    pub fn start_lat_lon(&self) -> LatLon {
        LatLon::new(self.start.lat, self.start.lon)
    }

    pub fn flag_lat_lon(&self) -> LatLon {
        LatLon::new(self.flag.lat, self.flag.lon)
    }

    pub fn release_lat_lon(&self) -> LatLon {
        LatLon::new(self.cansat.release_lat, self.cansat.release_lon)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
name = "t"
[start]
lat = 39.79
lon = -119.97
[flag]
lat = 39.79
lon = -119.97
[cansat]
release_lat = 39.79
release_lon = -119.98
"#;

    pub(crate) fn white_lake_path() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/white_lake.toml")
    }

    #[test]
    fn white_lake_loads_and_resolves_its_map() {
        let s = Scenario::load(&white_lake_path()).expect("white_lake.toml loads");
        assert_eq!(s.name, "white_lake");
        let map = s.map.expect("has a map");
        assert!(map.ends_with("../maps/white_lake.json"), "{map:?}");
        assert!(map.starts_with(white_lake_path().parent().expect("dir")));
        assert_eq!(s.gps.rate_hz, 2.0);
        assert!(s.beacon.loss >= 0.2);
    }

    #[test]
    fn minimal_scenario_gets_defaults() {
        let s = Scenario::from_toml(MINIMAL, "mem.toml").expect("valid");
        assert_eq!(s.seed, 1);
        assert_eq!(s.rover, RoverParams::default());
        assert_eq!(s.cansat.release_alt_agl_m, 3000.0);
        assert!(s.map.is_none() && s.faults.is_empty());
    }

    #[test]
    fn out_of_range_value_names_file_and_field() {
        let text = format!("{MINIMAL}[gps]\nrate_hz = 10\n");
        let e = Scenario::from_toml(&text, "dir/x.toml").expect_err("rate 10 refused");
        assert_eq!(e.field(), Some("gps.rate_hz"));
        let msg = e.to_string();
        assert!(msg.starts_with("dir/x.toml: gps.rate_hz:"), "{msg}");
    }

    #[test]
    fn unknown_field_is_refused_with_its_line() {
        let text = format!("{MINIMAL}[beacon]\nlos = 0.5\n");
        let e = Scenario::from_toml(&text, "x.toml").expect_err("typo refused");
        let msg = e.to_string();
        assert!(msg.contains("los") && msg.contains("x.toml"), "{msg}");
        match e {
            ScenarioError::Parse { line, .. } => assert_eq!(line, 13, "{msg}"),
            other => panic!("expected a parse error, got {other}"),
        }
    }

    #[test]
    fn wrong_type_and_missing_section_are_refused() {
        let text = format!("{MINIMAL}[wind]\nspeed_mps = \"strong\"\n");
        let msg = Scenario::from_toml(&text, "x.toml")
            .expect_err("string speed")
            .to_string();
        assert!(msg.contains("speed_mps"), "{msg}");
        let no_flag = MINIMAL.replace("[flag]\nlat = 39.79\nlon = -119.97\n", "");
        let msg = Scenario::from_toml(&no_flag, "x.toml")
            .expect_err("no flag")
            .to_string();
        assert!(msg.contains("flag"), "{msg}");
    }

    #[test]
    fn faults_are_checked_against_their_device() {
        let stuck_drive =
            format!("{MINIMAL}[[faults]]\ndevice = \"drive\"\nat_s = 5\nkind = \"stuck\"\n");
        let e = Scenario::from_toml(&stuck_drive, "x.toml").expect_err("stuck drive");
        assert_eq!(e.field(), Some("faults[0].kind"));
        let bias_no_value =
            format!("{MINIMAL}[[faults]]\ndevice = \"compass\"\nat_s = 5\nkind = \"bias\"\n");
        let e = Scenario::from_toml(&bias_no_value, "x.toml").expect_err("no value");
        assert_eq!(e.field(), Some("faults[0].value_deg"));
        let ok = format!(
            "{MINIMAL}[[faults]]\ndevice = \"compass\"\nat_s = 5\nduration_s = 10\nkind = \"bias\"\nvalue_deg = 90\n"
        );
        let s = Scenario::from_toml(&ok, "x.toml").expect("valid fault");
        assert!(!s.faults[0].active_at(4.9));
        assert!(s.faults[0].active_at(5.0));
        assert!(!s.faults[0].active_at(15.0));
    }

    #[test]
    fn camera_sections_default_and_are_checked() {
        let s = Scenario::from_toml(MINIMAL, "x.toml").expect("valid");
        assert_eq!(s.camera, CameraParams::default());
        assert_eq!(s.lighting, LightingParams::default());
        assert_eq!(s.camera_options.arm_in_view, ArmInView::Never);
        let ok = format!(
            "{MINIMAL}[camera]\nwidth = 320\nheight = 240\npatch_rect = [280, 200, 310, 230]\n\
             [lighting]\nsun_elevation_deg = 10\nsun_azimuth_deg = 270\n\
             [camera_options]\narm_in_view = \"wind\"\npatch_shadow = true\n"
        );
        let s = Scenario::from_toml(&ok, "x.toml").expect("valid camera");
        assert_eq!(s.camera.width, 320);
        assert_eq!(s.camera_options.arm_in_view, ArmInView::Wind);
        for (section, line, field) in [
            ("camera", "width = 8", "camera.width"),
            ("camera", "height = 5000", "camera.height"),
            ("camera", "hfov_deg = 175", "camera.hfov_deg"),
            ("camera", "hfov_deg = 5", "camera.hfov_deg"),
            ("camera", "fps = 0", "camera.fps"),
            ("camera", "fps = 120", "camera.fps"),
            ("camera", "mount_height_m = 0.01", "camera.mount_height_m"),
            ("camera", "tilt_deg = 70", "camera.tilt_deg"),
            (
                "camera",
                "patch_rect = [600, 400, 660, 460]",
                "camera.patch_rect",
            ),
            (
                "camera",
                "patch_rect = [600, 400, 600, 460]",
                "camera.patch_rect",
            ),
            (
                "lighting",
                "sun_elevation_deg = 95",
                "lighting.sun_elevation_deg",
            ),
            (
                "lighting",
                "sun_elevation_deg = -20",
                "lighting.sun_elevation_deg",
            ),
            (
                "lighting",
                "sun_azimuth_deg = 400",
                "lighting.sun_azimuth_deg",
            ),
            (
                "camera_options",
                "arm_wind_threshold_mps = -1",
                "camera_options.arm_wind_threshold_mps",
            ),
        ] {
            let text = format!("{MINIMAL}[{section}]\n{line}\n");
            let e = Scenario::from_toml(&text, "x.toml").expect_err(line);
            assert_eq!(e.field(), Some(field), "{line}: {e}");
            assert!(e.to_string().starts_with("x.toml: "), "{e}");
        }
        // A smaller frame needs the patch moved inside it.
        let small = format!("{MINIMAL}[camera]\nwidth = 320\nheight = 240\n");
        let e = Scenario::from_toml(&small, "x.toml").expect_err("patch outside");
        assert_eq!(e.field(), Some("camera.patch_rect"));
        for bad in [
            "[camera]\nfov = 60\n",
            "[lighting]\nsun_el = 3\n",
            "[camera_options]\narm_in_view = \"sometimes\"\n",
        ] {
            let e = Scenario::from_toml(&format!("{MINIMAL}{bad}"), "x.toml").expect_err(bad);
            assert!(matches!(e, ScenarioError::Parse { .. }), "{bad}: {e}");
        }
    }

    #[test]
    fn missing_file_names_it() {
        let e = Scenario::load(Path::new("/nonexistent/s.toml")).expect_err("missing");
        assert!(e.to_string().contains("/nonexistent/s.toml"));
    }
}
