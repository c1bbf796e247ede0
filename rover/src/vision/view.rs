//! One processed frame as a viewer sees it: the camera's picture, what the
//! detector made of it (mask included) and the settings it used. The
//! blobfinder keeps one only while someone watches (the calibration page);
//! the control loop hands it to the ground station, which encodes it on its
//! own threads.

use super::config::Rect;
use super::detector::Detection;
use crate::devices::{Frame, MissionTime};
use std::sync::Arc;

#[derive(Debug, Clone)]
pub struct VisionView {
    /// When the frame was taken (mission time).
    pub stamp: MissionTime,
    pub frame: Arc<Frame>,
    /// The detection of this frame; its `mask` is always set.
    pub detection: Detection,
    /// The sample-patch rectangle used for this frame.
    pub patch: Rect,
    /// The drift bound in force (`max_patch_drift`).
    pub max_patch_drift: f64,
    /// Whether a calibrated reference exists to fall back to.
    pub has_reference: bool,
    /// The profile last activated, if the settings are still its.
    pub profile: Option<String>,
    /// The calibration revision this frame was processed with (0: the
    /// configuration the run started with, +1 for each calibration applied).
    pub revision: u64,
}
