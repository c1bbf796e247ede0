//! The calibration profile's camera controls (`CameraControls`) as OpenCV
//! capture properties, in the V4L2 backend's conventions:
//!
//! - gain: `CAP_PROP_GAIN` (V4L2_CID_GAIN). The profile gives a fraction of
//!   the device's range; OpenCV's V4L2 backend maps [0, 1] onto the
//!   control's own minimum..maximum only in its "normalised" mode
//!   (`CAP_PROP_MODE` = 1), so that mode is switched on for this one
//!   property and off again: everything else here is in raw V4L2 units.
//! - exposure: `CAP_PROP_AUTO_EXPOSURE` (V4L2_CID_EXPOSURE_AUTO, a menu:
//!   0 auto, 1 manual, 2 shutter priority, 3 aperture priority) and
//!   `CAP_PROP_EXPOSURE` (V4L2_CID_EXPOSURE_ABSOLUTE, in units of 100 µs).
//!   A manual exposure selects menu entry 1 and then writes
//!   `ms × 10`; no exposure in the profile gives the exposure back to the
//!   camera: aperture priority (3), the "auto" of UVC webcams, or full
//!   auto (0) on sensors that offer that instead.
//! - white-balance lock: `CAP_PROP_AUTO_WB` (V4L2_CID_AUTO_WHITE_BALANCE,
//!   a boolean): locked = 0 (auto white balance off, the gains stay where
//!   they are), unlocked = 1.
//!
//! Controls are applied gain, exposure, white balance; the first one the
//! device refuses stops the rest and is named in the error (the ones
//! before it stay applied).

use super::source::FrameSource;
use crate::devices::{CameraControlSupport, CameraControls, DeviceError, DeviceErrorKind};
use opencv::videoio::{
    CAP_PROP_AUTO_EXPOSURE, CAP_PROP_AUTO_WB, CAP_PROP_EXPOSURE, CAP_PROP_GAIN, CAP_PROP_MODE,
};

/// V4L2_EXPOSURE_AUTO.
pub const EXPOSURE_AUTO: f64 = 0.0;
/// V4L2_EXPOSURE_MANUAL.
pub const EXPOSURE_MANUAL: f64 = 1.0;
/// V4L2_EXPOSURE_APERTURE_PRIORITY.
pub const EXPOSURE_APERTURE_PRIORITY: f64 = 3.0;
/// V4L2_CID_EXPOSURE_ABSOLUTE counts 100 µs.
pub const EXPOSURE_UNITS_PER_MS: f64 = 10.0;

fn refused(message: String) -> DeviceError {
    DeviceError::new("camera", DeviceErrorKind::Fault, message)
}

/// Which controls the device has (a control it can report is one it has).
pub fn probe(source: &dyn FrameSource) -> CameraControlSupport {
    CameraControlSupport {
        gain: source.get(CAP_PROP_GAIN).is_some(),
        exposure: source.get(CAP_PROP_EXPOSURE).is_some(),
        white_balance_lock: source.get(CAP_PROP_AUTO_WB).is_some(),
    }
}

/// Checks `controls` against the ranges and against what the device has,
/// before anything is touched.
pub fn check(controls: &CameraControls, support: CameraControlSupport) -> Result<(), DeviceError> {
    controls
        .validate()
        .map_err(|(field, message)| refused(format!("{field}: {message}")))?;
    let missing = controls.unsupported_by(support);
    if missing.is_empty() {
        Ok(())
    } else {
        Err(refused(format!(
            "this camera has no {} control",
            missing.join(", ")
        )))
    }
}

/// Applies a profile's controls to the device.
pub fn apply(source: &mut dyn FrameSource, controls: &CameraControls) -> Result<(), DeviceError> {
    let support = probe(source);
    check(controls, support)?;
    if let Some(gain) = controls.gain {
        set_gain(source, gain)?;
    }
    match controls.exposure_ms {
        Some(ms) => set_manual_exposure(source, ms)?,
        None if support.exposure => set_auto_exposure(source)?,
        None => {}
    }
    if let Some(lock) = controls.white_balance_lock {
        let auto_wb = if lock { 0.0 } else { 1.0 };
        if !source.set(CAP_PROP_AUTO_WB, auto_wb) {
            return Err(refused(format!(
                "the camera refused white_balance_lock = {lock} (auto white balance {})",
                if lock { "off" } else { "on" }
            )));
        }
    }
    tracing::info!(
        target: "camera",
        gain = controls.gain,
        exposure_ms = controls.exposure_ms,
        white_balance_lock = controls.white_balance_lock,
        gain_raw = source.get(CAP_PROP_GAIN),
        exposure_raw = source.get(CAP_PROP_EXPOSURE),
        "camera controls applied"
    );
    Ok(())
}

fn set_gain(source: &mut dyn FrameSource, gain: f64) -> Result<(), DeviceError> {
    if !source.set(CAP_PROP_MODE, 1.0) {
        return Err(refused(
            "gain: the camera cannot take gain as a fraction of its range (no normalised mode)"
                .into(),
        ));
    }
    let accepted = source.set(CAP_PROP_GAIN, gain);
    let raw_again = source.set(CAP_PROP_MODE, 0.0);
    if !accepted {
        return Err(refused(format!("the camera refused gain = {gain}")));
    }
    if !raw_again {
        return Err(refused(
            "gain: the camera did not return to raw units after setting it".into(),
        ));
    }
    Ok(())
}

fn set_manual_exposure(source: &mut dyn FrameSource, ms: f64) -> Result<(), DeviceError> {
    // A sensor without the auto/manual menu is always manual.
    if source.get(CAP_PROP_AUTO_EXPOSURE).is_some()
        && !source.set(CAP_PROP_AUTO_EXPOSURE, EXPOSURE_MANUAL)
    {
        return Err(refused(
            "the camera refused manual exposure (auto exposure stays on)".into(),
        ));
    }
    let units = (ms * EXPOSURE_UNITS_PER_MS).round().max(1.0);
    if !source.set(CAP_PROP_EXPOSURE, units) {
        return Err(refused(format!(
            "the camera refused exposure_ms = {ms} ({units} x 100 us)"
        )));
    }
    Ok(())
}

fn set_auto_exposure(source: &mut dyn FrameSource) -> Result<(), DeviceError> {
    if source.get(CAP_PROP_AUTO_EXPOSURE).is_none() {
        // Nothing to give back to: the exposure is whatever was set last.
        return Ok(());
    }
    if source.set(CAP_PROP_AUTO_EXPOSURE, EXPOSURE_APERTURE_PRIORITY)
        || source.set(CAP_PROP_AUTO_EXPOSURE, EXPOSURE_AUTO)
    {
        Ok(())
    } else {
        Err(refused(
            "the camera refused auto exposure (no exposure_ms in the profile)".into(),
        ))
    }
}
