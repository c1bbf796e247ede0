//! A calibration: the vision settings a field team tunes as the light
//! changes (sample patch, threshold margins, blob area limits, morphology,
//! the reference patch) and the camera's controls. It is what the
//! calibration page edits, what `calibration/<name>.toml` profiles hold and
//! what the running blobfinder applies from its next frame.
//!
//! The frame size and the mask-keeping switch are not part of it: they
//! belong to the camera and to whoever watches, not to the light.

use super::config::{ChannelMargin, Morphology, Rect, VisionConfig};
use super::patch::PatchStats;
use super::VisionError;
use crate::devices::{CameraControlSupport, CameraControls};
use serde::{Deserialize, Serialize};

/// The `vision` half of a calibration: every `VisionConfig` field but the
/// frame size and `keep_mask`. All fields are required in a file or a
/// request (an omitted `ignore_above_row` or `reference` means none), so a
/// profile always says everything it means.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VisionSettings {
    pub patch: Rect,
    pub margin_r: ChannelMargin,
    pub margin_g: ChannelMargin,
    pub min_brightness: u16,
    pub max_brightness_ratio: f64,
    pub min_area: u32,
    pub max_area: u32,
    pub morphology: Morphology,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ignore_above_row: Option<u32>,
    pub max_patch_drift: f64,
    pub min_patch_valid_fraction: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<PatchStats>,
}

impl VisionSettings {
    pub fn of(config: &VisionConfig) -> Self {
        Self {
            patch: config.patch,
            margin_r: config.margin_r,
            margin_g: config.margin_g,
            min_brightness: config.min_brightness,
            max_brightness_ratio: config.max_brightness_ratio,
            min_area: config.min_area,
            max_area: config.max_area,
            morphology: config.morphology,
            ignore_above_row: config.ignore_above_row,
            max_patch_drift: config.max_patch_drift,
            min_patch_valid_fraction: config.min_patch_valid_fraction,
            reference: config.reference,
        }
    }

    /// `base` (frame size, mask switch) with these settings.
    pub fn apply_to(&self, base: &VisionConfig) -> VisionConfig {
        VisionConfig {
            frame_width: base.frame_width,
            frame_height: base.frame_height,
            keep_mask: base.keep_mask,
            patch: self.patch,
            margin_r: self.margin_r,
            margin_g: self.margin_g,
            min_brightness: self.min_brightness,
            max_brightness_ratio: self.max_brightness_ratio,
            min_area: self.min_area,
            max_area: self.max_area,
            morphology: self.morphology,
            ignore_above_row: self.ignore_above_row,
            max_patch_drift: self.max_patch_drift,
            min_patch_valid_fraction: self.min_patch_valid_fraction,
            reference: self.reference,
        }
    }
}

/// Vision settings plus camera controls.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    pub vision: VisionSettings,
    #[serde(default)]
    pub camera: CameraControls,
}

/// A calibration that cannot be used: `field` is its path in the
/// calibration (`vision.min_area`, `camera.gain`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, thiserror::Error)]
#[error("{field}: {message}")]
pub struct CalibrationError {
    pub field: String,
    pub message: String,
}

impl Calibration {
    pub fn of(config: &VisionConfig) -> Self {
        Self {
            vision: VisionSettings::of(config),
            camera: CameraControls::default(),
        }
    }

    /// Checks every value for a camera of `base`'s frame size with the
    /// controls `support` lists; the error names the first bad field.
    pub fn validate(
        &self,
        base: &VisionConfig,
        support: CameraControlSupport,
    ) -> Result<VisionConfig, CalibrationError> {
        let config = self.vision.apply_to(base);
        config.validate().map_err(|e| match e {
            VisionError::Config { field, message } => CalibrationError {
                field: format!("vision.{field}"),
                message,
            },
            other => CalibrationError {
                field: "vision".into(),
                message: other.to_string(),
            },
        })?;
        self.camera
            .validate()
            .map_err(|(field, message)| CalibrationError {
                field: format!("camera.{field}"),
                message,
            })?;
        if let Some(name) = self.camera.unsupported_by(support).first() {
            let field = if *name == "exposure" {
                "exposure_ms"
            } else {
                name
            };
            return Err(CalibrationError {
                field: format!("camera.{field}"),
                message: format!("this camera has no {name} control"),
            });
        }
        Ok(config)
    }

    /// Reads a profile file's text (TOML). Only the syntax and the field
    /// names are checked here; `validate` checks the values.
    pub fn from_toml(text: &str) -> Result<Self, CalibrationError> {
        toml::from_str(text).map_err(|e| {
            let message = e.to_string();
            CalibrationError {
                field: toml_field(&message).unwrap_or_default(),
                message: message.trim_end().replace('\n', " "),
            }
        })
    }

    pub fn to_toml(&self) -> String {
        // Every field is a number, string, table or array of numbers:
        // serialising cannot fail.
        toml::to_string(self).unwrap_or_default()
    }
}

/// The field a TOML error names, between backticks.
fn toml_field(message: &str) -> Option<String> {
    let start = message.find('`')? + 1;
    let len = message[start..].find('`')?;
    Some(message[start..start + len].to_string())
}

/// The outcome of one `SetCalibration` command, by its id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CalibrationOutcome {
    pub id: u64,
    /// None when applied.
    pub error: Option<CalibrationError>,
}

/// What the running blobfinder uses, published by the control loop at
/// the start and after every calibration command.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationState {
    pub calibration: Calibration,
    /// The profile last activated, until a change that is not a profile.
    pub profile: Option<String>,
    pub frame_width: u32,
    pub frame_height: u32,
    /// Which camera controls the device has.
    pub camera_controls: CameraControlSupport,
    /// Calibrations applied since the start.
    pub revision: u64,
    #[serde(skip)]
    pub last_outcome: Option<CalibrationOutcome>,
}

impl CalibrationState {
    /// The frame size and mask switch of the running detector, for
    /// validating a calibration before it is sent.
    pub fn base_config(&self) -> VisionConfig {
        VisionConfig {
            frame_width: self.frame_width,
            frame_height: self.frame_height,
            ..VisionConfig::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all_controls() -> CameraControlSupport {
        CameraControlSupport {
            gain: true,
            exposure: true,
            white_balance_lock: true,
        }
    }

    #[test]
    fn a_calibration_round_trips_through_its_file_and_config() {
        let mut cfg = VisionConfig {
            ignore_above_row: Some(95),
            ..VisionConfig::default()
        };
        cfg.reference = Some(PatchStats {
            pixels: 3600,
            valid_pixels: 3600,
            mean_rgb: [230.0, 110.0, 40.0],
            mean_sum: 380.0,
            mean_r: 0.605,
            std_r: 0.01,
            mean_g: 0.289,
            std_g: 0.01,
            scene_rgb: [200.0, 185.0, 160.0],
        });
        let mut cal = Calibration::of(&cfg);
        cal.camera.gain = Some(0.25);
        let text = cal.to_toml();
        let back = Calibration::from_toml(&text).unwrap();
        assert_eq!(back, cal);
        let applied = back.validate(&cfg, all_controls()).unwrap();
        assert_eq!(applied, cfg);
        // Without a horizon or reference the keys are simply absent.
        let plain = Calibration::of(&VisionConfig::default()).to_toml();
        assert!(!plain.contains("ignore_above_row") && !plain.contains("reference"));
        assert_eq!(
            Calibration::from_toml(&plain).unwrap(),
            Calibration::of(&VisionConfig::default())
        );
    }

    #[test]
    fn bad_values_name_their_field_in_the_calibration() {
        let base = VisionConfig::default();
        let good = Calibration::of(&base);
        type Change = Box<dyn Fn(&mut Calibration)>;
        let cases: Vec<(&str, Change)> = vec![
            ("vision.min_area", Box::new(|c| c.vision.min_area = 0)),
            (
                "vision.min_area",
                Box::new(|c| c.vision.max_area = c.vision.min_area - 1),
            ),
            (
                "vision.patch",
                Box::new(|c| c.vision.patch = Rect::new(620, 0, 40, 40)),
            ),
            (
                "vision.margin_g.sigmas",
                Box::new(|c| c.vision.margin_g.sigmas = -1.0),
            ),
            ("camera.gain", Box::new(|c| c.camera.gain = Some(1.5))),
            (
                "camera.exposure_ms",
                Box::new(|c| c.camera.exposure_ms = Some(0.0)),
            ),
        ];
        for (field, change) in cases {
            let mut c = good.clone();
            change(&mut c);
            let e = c.validate(&base, all_controls()).unwrap_err();
            assert_eq!(e.field, field, "{e}");
        }
        // A control the camera lacks is refused by name.
        let mut c = good.clone();
        c.camera.exposure_ms = Some(10.0);
        let e = c
            .validate(&base, CameraControlSupport::default())
            .unwrap_err();
        assert_eq!(e.field, "camera.exposure_ms");
        assert!(e.message.contains("no exposure control"), "{e}");
        assert!(good
            .validate(&base, CameraControlSupport::default())
            .is_ok());
    }

    #[test]
    fn unknown_and_missing_fields_in_a_file_are_refused() {
        let text = Calibration::of(&VisionConfig::default()).to_toml();
        let e = Calibration::from_toml(&text.replace("min_area", "min_aera")).unwrap_err();
        assert!(e.message.contains("min_aera"), "{e}");
        let e = Calibration::from_toml("[vision]\nmin_area = 3\n").unwrap_err();
        assert!(e.message.contains("missing field"), "{e}");
    }
}
