//! The rover configuration file (TOML, one per row of thesis Table 3-1 in
//! `configs/`): which devices to open with which driver, the tasks asked
//! for (the thesis's arm command-line switch and A* compile option), each
//! behaviour's parameters and each abstract behaviour's weights.

use super::actuator::ActuatorConfig;
use super::can_approach::ApproachConfig;
use crate::behaviors::arm_pickup::ArmPickupConfig;
use crate::behaviors::astar_search_map::AStarSearchMapConfig;
use crate::behaviors::camera_attract::CameraAttractConfig;
use crate::behaviors::descent_wind::DescentWindConfig;
use crate::behaviors::pose_estimator::PoseEstimatorConfig;
use crate::behaviors::sonar_wander::SonarWanderConfig;
use crate::behaviors::waypoint_attract::WaypointAttractConfig;
use crate::behaviors::waypoint_tracker::WaypointTrackerConfig;
use crate::devices::DeviceKind;
use crate::vision::VisionConfig;

/// A device's config entry lives beside the driver registry, the one list
/// of driver names; a config holds one per device.
pub use crate::drivers::registry::DeviceEntry;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// A problem with a configuration file, naming the file and the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {message}")]
pub struct ConfigError {
    pub file: String,
    pub message: String,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RoverConfig {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Devices to open, by kind. A kind not listed is absent.
    #[serde(default)]
    pub devices: BTreeMap<DeviceKind, DeviceEntry>,
    #[serde(default)]
    pub tasks: TaskRequest,
    #[serde(default)]
    pub controller: ControllerParams,
    #[serde(default)]
    pub actuator: ActuatorConfig,
    #[serde(default)]
    pub pose_estimator: PoseEstimatorConfig,
    #[serde(default)]
    pub waypoint_attract: WaypointAttractConfig,
    #[serde(default)]
    pub waypoint_tracker: WaypointTrackerConfig,
    #[serde(default)]
    pub astar_search_map: AStarSearchMapConfig,
    #[serde(default)]
    pub sonar_wander: SonarWanderConfig,
    #[serde(default)]
    pub camera_attract: CameraAttractConfig,
    #[serde(default)]
    pub arm_pickup: ArmPickupConfig,
    /// The wind read off the CanSat's descent (where the canopy lies).
    #[serde(default)]
    pub descent_wind: DescentWindConfig,
    /// Coming at the can from upwind of its canopy.
    #[serde(default)]
    pub approach: ApproachConfig,
    /// The fence guard that keeps the rover out of no-go cells.
    #[serde(default)]
    pub fence: super::fence::FenceConfig,
    /// The blobfinder's colour-blob detection (a camera-based one).
    #[serde(default)]
    pub vision: VisionConfig,
    /// Weights of the primitive behaviours in each abstract behaviour.
    pub weights: Weights,
}

/// What the team asks the rover to do (the thesis's switches).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TaskRequest {
    /// Use the arm to pick the CanSat up (thesis: a command-line option).
    pub arm: bool,
    /// Plan around no-go zones with A* (thesis: a compile-time option).
    pub astar: bool,
    /// Narrows the abstract behaviours to these (e.g. [3], [1, 3], [2]);
    /// none = every one the devices allow.
    pub behaviors: Option<Vec<u8>>,
}

impl Default for TaskRequest {
    fn default() -> Self {
        Self {
            arm: true,
            astar: true,
            behaviors: None,
        }
    }
}

impl TaskRequest {
    /// Whether abstract behaviour `n` may run.
    pub fn allows(&self, n: u8) -> bool {
        self.behaviors.as_ref().is_none_or(|b| b.contains(&n))
    }

    /// Parses a `--tasks` list such as "1,3".
    pub fn parse_behaviors(text: &str) -> Result<Vec<u8>, String> {
        let mut out = Vec::new();
        for part in text.split(',') {
            match part.trim() {
                "1" => out.push(1),
                "2" => out.push(2),
                "3" => out.push(3),
                other => {
                    return Err(format!(
                        "--tasks: {other:?} is not an abstract behaviour (1, 2 or 3)"
                    ))
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        Ok(out)
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerParams {
    /// Control loop rate on real hardware and in simulation, Hz.
    pub tick_hz: f64,
    /// The flag counts as reached within this distance (estimated position).
    pub at_flag_m: f64,
    /// ...and once the estimate has stayed within it this long, the rover
    /// holding there: the re-check of the flag. A fix off by a multipath
    /// jump when the rover arrives jumps back within a minute or so (the
    /// 2007 rover stopped where a bad fix said the flag was).
    pub flag_settle_s: f64,
    /// While it settles, the estimate may wander this far from the flag
    /// (a stopped rover's fixes scatter by a metre); beyond, the fix has
    /// jumped and the rover drives back and settles again, m.
    pub flag_settle_radius_m: f64,
    /// Without a camera or arm: stop within this distance of the CanSat
    /// estimate, wait `acquire_dwell_s`, and assume it acquired (thesis 3.2.3).
    pub acquire_radius_m: f64,
    pub acquire_dwell_s: f64,
    /// Within this distance of the CanSat estimate the short game may start.
    pub short_game_range_m: f64,
    /// A device the active task needs that gives nothing for this long ends
    /// the mission with `device_failure`.
    pub device_failure_timeout_s: f64,
    /// After a pickup cycle, how long to look for confirmation.
    pub verify_s: f64,
    /// After a failed pickup, how long to back off before approaching again.
    pub backoff_s: f64,
    /// A rover without a drive tracks in place this long at most.
    pub short_game_timeout_s: f64,
    /// The basket must read empty this long before the CanSat counts as lost.
    pub lost_after_s: f64,
    /// Pickup tries (each from another side) before giving up the CanSat
    /// and going home (`pickup_failed`): an arm cycle, or, coming from
    /// upwind of the canopy, a whole sweep of them. Counted afresh after
    /// a confirmed pickup (a CanSat that falls out is a new pickup).
    pub max_pickup_attempts: u32,
    /// A camera or arm failed or silent this long while it is needed is
    /// lost: self-configuration runs again without it.
    pub device_lost_after_s: f64,
    /// With no path (or the search budget spent), hold still and re-plan
    /// this long before the goal counts as unreachable.
    pub no_path_hold_s: f64,
    /// The time budget: the drive home is reckoned at this speed...
    pub home_speed_mps: f64,
    /// ...plus this margin; with no more time left the rover goes home.
    pub home_margin_s: f64,
    /// A beacon estimate this low above the ground is a landed CanSat.
    pub landed_agl_m: f64,
    /// Carried, the CanSat's beacon stays this close to the rover; farther
    /// for `lost_after_s` x 10 means it fell out (the check without a
    /// basket sensor, and the re-check before declaring success).
    pub aboard_radius_m: f64,
    /// Before the beacon is GOOD, drive toward where the falling CanSat is
    /// forecast to land (false: hold at the start, as the thesis did).
    pub follow_descent: bool,
    /// ...holding once within this distance of the forecast, m...
    pub follow_descent_hold_m: f64,
    /// ...plus this much per second the CanSat still has to fall (the
    /// wind below it may not be the wind at it), m/s.
    pub follow_descent_hold_per_s: f64,
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self {
            tick_hz: 10.0,
            at_flag_m: 2.0,
            flag_settle_s: 40.0,
            flag_settle_radius_m: 2.5,
            acquire_radius_m: 5.0,
            acquire_dwell_s: 5.0,
            short_game_range_m: 25.0,
            device_failure_timeout_s: 120.0,
            verify_s: 1.5,
            backoff_s: 3.0,
            short_game_timeout_s: 60.0,
            lost_after_s: 1.0,
            max_pickup_attempts: 21,
            device_lost_after_s: 5.0,
            no_path_hold_s: 30.0,
            home_speed_mps: 2.5,
            home_margin_s: 30.0,
            landed_agl_m: 10.0,
            aboard_radius_m: 15.0,
            follow_descent: true,
            follow_descent_hold_m: 100.0,
            follow_descent_hold_per_s: 0.2,
        }
    }
}

/// Weights per abstract behaviour; a primitive not listed has weight 0.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Weights {
    pub behavior_1: BTreeMap<String, f64>,
    #[serde(default)]
    pub behavior_2: BTreeMap<String, f64>,
    pub behavior_3: BTreeMap<String, f64>,
}

/// The primitive behaviours with a trajectory each abstract behaviour may use (thesis 3.2.2.2).
pub const COMPOSITION_1: &[&str] = &["waypoint_attract", "sonar_wander"];
pub const COMPOSITION_2: &[&str] = &["waypoint_attract", "camera_attract"];
pub const COMPOSITION_3: &[&str] = &["waypoint_attract", "sonar_wander"];

impl Weights {
    pub fn weight(map: &BTreeMap<String, f64>, name: &str) -> f64 {
        map.get(name).copied().unwrap_or(0.0)
    }
}

impl RoverConfig {
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
            file: file.clone(),
            message: format!("cannot read: {e}"),
        })?;
        Self::from_toml(&text, &file)
    }

    pub fn from_toml(text: &str, file: &str) -> Result<Self, ConfigError> {
        let err = |message: String| ConfigError {
            file: file.to_string(),
            message,
        };
        let cfg: RoverConfig =
            toml::from_str(text).map_err(|e| err(e.to_string().trim_end().to_string()))?;
        cfg.validate().map_err(err)?;
        Ok(cfg)
    }

    fn validate(&self) -> Result<(), String> {
        for (kind, entry) in &self.devices {
            entry.validate(*kind)?;
        }
        for (section, map, allowed) in [
            (
                "weights.behavior_1",
                &self.weights.behavior_1,
                COMPOSITION_1,
            ),
            (
                "weights.behavior_2",
                &self.weights.behavior_2,
                COMPOSITION_2,
            ),
            (
                "weights.behavior_3",
                &self.weights.behavior_3,
                COMPOSITION_3,
            ),
        ] {
            for (name, w) in map {
                if !allowed.contains(&name.as_str()) {
                    return Err(format!(
                        "{section}.{name}: not part of this abstract behaviour (allowed: {})",
                        allowed.join(", ")
                    ));
                }
                if !w.is_finite() || *w < 0.0 || *w > 100.0 {
                    return Err(format!(
                        "{section}.{name}: weight {w} must be between 0 and 100"
                    ));
                }
            }
        }
        self.approach.check()?;
        let w = &self.descent_wind;
        for (name, v, lo, hi) in [
            ("max_alt_agl_m", w.max_alt_agl_m, 0.0, 20_000.0),
            ("min_alt_agl_m", w.min_alt_agl_m, 0.0, 1000.0),
            ("window_s", w.window_s, 1.0, 3600.0),
            ("min_speed_mps", w.min_speed_mps, 0.0, 50.0),
        ] {
            if !(lo..=hi).contains(&v) {
                return Err(format!("descent_wind.{name}: {v} is outside {lo}..={hi}"));
            }
        }
        if !(2..=10_000).contains(&w.min_reports) {
            return Err(format!(
                "descent_wind.min_reports: {} is outside 2..=10000",
                w.min_reports
            ));
        }
        let c = &self.controller;
        if !(1..=100).contains(&c.max_pickup_attempts) {
            return Err(format!(
                "controller.max_pickup_attempts: {} is outside 1..=100",
                c.max_pickup_attempts
            ));
        }
        let positive = [
            ("controller.tick_hz", c.tick_hz, 0.5, 200.0),
            ("controller.at_flag_m", c.at_flag_m, 0.1, 100.0),
            ("controller.flag_settle_s", c.flag_settle_s, 0.0, 600.0),
            (
                "controller.flag_settle_radius_m",
                c.flag_settle_radius_m,
                0.1,
                100.0,
            ),
            ("controller.acquire_radius_m", c.acquire_radius_m, 0.1, 10.0),
            ("controller.acquire_dwell_s", c.acquire_dwell_s, 0.0, 600.0),
            (
                "controller.short_game_range_m",
                c.short_game_range_m,
                1.0,
                500.0,
            ),
            (
                "controller.device_failure_timeout_s",
                c.device_failure_timeout_s,
                1.0,
                36_000.0,
            ),
            ("controller.verify_s", c.verify_s, 0.0, 60.0),
            ("controller.backoff_s", c.backoff_s, 0.0, 60.0),
            (
                "controller.device_lost_after_s",
                c.device_lost_after_s,
                0.1,
                600.0,
            ),
            ("controller.no_path_hold_s", c.no_path_hold_s, 0.0, 600.0),
            ("controller.home_speed_mps", c.home_speed_mps, 0.1, 20.0),
            ("controller.home_margin_s", c.home_margin_s, 0.0, 3600.0),
            ("controller.landed_agl_m", c.landed_agl_m, 0.0, 1000.0),
            ("controller.aboard_radius_m", c.aboard_radius_m, 1.0, 1000.0),
            (
                "controller.follow_descent_hold_m",
                c.follow_descent_hold_m,
                0.0,
                10_000.0,
            ),
            (
                "controller.follow_descent_hold_per_s",
                c.follow_descent_hold_per_s,
                0.0,
                100.0,
            ),
            (
                "pose_estimator.compass_offset_deg",
                self.pose_estimator.compass_offset_deg,
                -180.0,
                180.0,
            ),
            (
                "controller.short_game_timeout_s",
                c.short_game_timeout_s,
                1.0,
                36_000.0,
            ),
            ("controller.lost_after_s", c.lost_after_s, 0.0, 600.0),
            ("actuator.max_speed", self.actuator.max_speed, 0.01, 1.0),
            (
                "actuator.turn_full_scale_deg",
                self.actuator.turn_full_scale_deg,
                1.0,
                180.0,
            ),
            (
                "actuator.speed_slew_per_s",
                self.actuator.speed_slew_per_s,
                0.01,
                100.0,
            ),
            (
                "actuator.turn_slew_per_s",
                self.actuator.turn_slew_per_s,
                0.01,
                100.0,
            ),
            (
                "pose_estimator.alpha",
                self.pose_estimator.alpha,
                0.001,
                1.0,
            ),
            ("pose_estimator.beta", self.pose_estimator.beta, 0.0, 1.0),
            (
                "pose_estimator.gps_timeout_s",
                self.pose_estimator.gps_timeout_s,
                0.1,
                600.0,
            ),
            (
                "pose_estimator.compass_timeout_s",
                self.pose_estimator.compass_timeout_s,
                0.1,
                600.0,
            ),
            (
                "pose_estimator.top_speed_mps",
                self.pose_estimator.top_speed_mps,
                0.1,
                50.0,
            ),
            (
                "waypoint_attract.waypoint_reached_m",
                self.waypoint_attract.waypoint_reached_m,
                0.1,
                1000.0,
            ),
            (
                "waypoint_attract.slowdown_m",
                self.waypoint_attract.slowdown_m,
                0.1,
                1000.0,
            ),
            (
                "waypoint_attract.min_magnitude",
                self.waypoint_attract.min_magnitude,
                0.0,
                1.0,
            ),
            (
                "waypoint_attract.arrived_m",
                self.waypoint_attract.arrived_m,
                0.0,
                100.0,
            ),
            (
                "waypoint_tracker.good_alt_agl_m",
                self.waypoint_tracker.good_alt_agl_m,
                0.0,
                12_000.0,
            ),
            (
                "waypoint_tracker.tentative_timeout_s",
                self.waypoint_tracker.tentative_timeout_s,
                0.0,
                36_000.0,
            ),
            (
                "waypoint_tracker.stale_after_s",
                self.waypoint_tracker.stale_after_s,
                0.1,
                36_000.0,
            ),
            (
                "waypoint_tracker.max_plausible_speed_mps",
                self.waypoint_tracker.max_plausible_speed_mps,
                1.0,
                1000.0,
            ),
            (
                "astar_search_map.clearance_m",
                self.astar_search_map.clearance_m,
                0.0,
                1000.0,
            ),
            (
                "sonar_wander.open_threshold_m",
                self.sonar_wander.open_threshold_m,
                0.05,
                100.0,
            ),
            (
                "astar_search_map.replan_interval_s",
                self.astar_search_map.replan_interval_s,
                0.1,
                36_000.0,
            ),
            (
                "astar_search_map.goal_change_m",
                self.astar_search_map.goal_change_m,
                0.0,
                100_000.0,
            ),
        ];
        for (field, value, lo, hi) in positive {
            if !value.is_finite() || value < lo || value > hi {
                return Err(format!("{field}: {value} is outside {lo}..={hi}"));
            }
        }
        if let Some(b) = &self.tasks.behaviors {
            if b.is_empty() || b.iter().any(|n| !(1..=3).contains(n)) {
                return Err(format!(
                    "tasks.behaviors: {b:?} must list abstract behaviours 1, 2 or 3"
                ));
            }
        }
        self.vision.validate().map_err(|e| format!("vision.{e}"))?;
        if self.astar_search_map.budget_nodes == 0 {
            return Err("astar_search_map.budget_nodes: must be at least 1".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
name = "t"
[devices.gps]
driver = "sim"
[weights.behavior_1]
waypoint_attract = 1.0
[weights.behavior_3]
waypoint_attract = 1.0
"#;

    #[test]
    fn minimal_config_loads_with_defaults() {
        let cfg = RoverConfig::from_toml(MINIMAL, "t.toml").expect("valid");
        assert_eq!(cfg.devices.len(), 1);
        assert!(cfg.tasks.astar);
        assert_eq!(cfg.controller.tick_hz, 10.0);
    }

    #[test]
    fn hardware_entries_are_checked_field_by_field() {
        let hw = |extra: &str| {
            MINIMAL.replace(
                "driver = \"sim\"",
                &format!("driver = \"nmea_gps\"\nport = \"/dev/ttyS1\"\n{extra}"),
            )
        };
        let cfg = RoverConfig::from_toml(
            &hw("baud = 4800\ndata_bits = 8\nparity = \"none\"\nstop_bits = 1\ntimeout_ms = 3000"),
            "c.toml",
        )
        .expect("valid");
        let gps = &cfg.devices[&DeviceKind::Gps];
        assert_eq!(
            (gps.baud, gps.data_bits, gps.timeout_ms),
            (Some(4800), Some(8), Some(3000))
        );
        let cases = [
            (hw("parity = \"mark\""), "devices.gps.parity"),
            (hw("data_bits = 9"), "devices.gps.data_bits"),
            (hw("stop_bits = 3"), "devices.gps.stop_bits"),
            (hw("baud = 0"), "devices.gps.baud"),
            (hw("timeout_ms = 0"), "devices.gps.timeout_ms"),
            (hw("").replace("port = \"/dev/ttyS1\"\n", ""), "devices.gps.port"),
            (hw("").replace("nmea_gps", "ax2550"), "devices.gps.driver"),
            (
                MINIMAL.replace(
                    "[devices.gps]\ndriver = \"sim\"",
                    "[devices.blobfinder]\ndriver = \"frame_stream\"\nport = \"/tmp/c.sock\"\nbaud = 9600",
                ),
                "devices.blobfinder.baud",
            ),
        ];
        for (text, field) in cases {
            let e = RoverConfig::from_toml(&text, "c.toml").expect_err(field);
            assert!(e.to_string().contains(field), "{field}: {e}");
        }
        let e = RoverConfig::from_toml(&hw("").replace("nmea_gps", "ax2550"), "c.toml")
            .expect_err("wrong kind");
        assert!(
            e.to_string().contains("nmea_gps"),
            "names the fitting driver: {e}"
        );
    }

    #[test]
    fn errors_name_the_file_and_the_field() {
        let unknown_device = MINIMAL.replace("devices.gps", "devices.lidar");
        let e = RoverConfig::from_toml(&unknown_device, "c.toml").expect_err("unknown kind");
        assert!(
            e.to_string().starts_with("c.toml:") && e.to_string().contains("lidar"),
            "{e}"
        );

        let bad_driver = MINIMAL.replace("driver = \"sim\"", "driver = \"player\"");
        let e = RoverConfig::from_toml(&bad_driver, "c.toml").expect_err("bad driver");
        assert!(e.to_string().contains("devices.gps.driver"), "{e}");

        let bad_weight = MINIMAL.replace(
            "[weights.behavior_3]",
            "[weights.behavior_3]\ncamera_attract = 1.0",
        );
        let e = RoverConfig::from_toml(&bad_weight, "c.toml").expect_err("wrong composition");
        assert!(
            e.to_string().contains("weights.behavior_3.camera_attract"),
            "{e}"
        );

        let bad_value = format!("{MINIMAL}\n[controller]\ntick_hz = -3\n");
        let e = RoverConfig::from_toml(&bad_value, "c.toml").expect_err("negative rate");
        assert!(e.to_string().contains("controller.tick_hz"), "{e}");

        let typo = format!("{MINIMAL}\n[controller]\ntickhz = 3\n");
        let e = RoverConfig::from_toml(&typo, "c.toml").expect_err("unknown field");
        assert!(
            e.to_string().contains("tickhz") && e.to_string().contains("line"),
            "{e}"
        );
    }
}
