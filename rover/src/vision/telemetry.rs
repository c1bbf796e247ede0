//! What the camera blobfinder reports each tick for the operator's
//! telemetry: its sample patch, the drift from the reference, the colour box
//! and the blobs it found.

use serde::Serialize;

/// What the blobfinder made of its last frame: the sample patch, its drift
/// from the calibrated reference and whether detection fell back to it.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct VisionTelemetry {
    /// Index of the last processed frame; null before the first.
    pub frame_index: Option<u64>,
    /// Mission seconds since that frame was taken.
    pub age_s: Option<f64>,
    pub patch: Option<PatchTelemetry>,
    /// Drift of the live patch from the reference (null without one).
    pub drift: Option<f64>,
    /// The bound beyond which the reference is used.
    pub max_drift: f64,
    /// The live patch was rejected (shaded, occluded, too dark) and the
    /// thresholds came from the reference.
    pub fallback: bool,
    /// The colour box used; null when there was none (no usable patch
    /// and no reference).
    pub thresholds: Option<super::Thresholds>,
    /// Blobs that passed the area filter.
    pub blobs: usize,
    pub largest_blob_area: Option<u32>,
    /// The calibration profile in use, if the settings are still its.
    pub profile: Option<String>,
}

/// The live sample patch's statistics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct PatchTelemetry {
    /// Mean chromaticity r = R/(R+G+B) and g = G/(R+G+B), and their spread.
    pub mean_r: f64,
    pub mean_g: f64,
    pub std_r: f64,
    pub std_g: f64,
    /// Mean R+G+B of the bright-enough pixels.
    pub mean_sum: f64,
    /// Fraction of the patch bright enough to measure.
    pub valid_fraction: f64,
}
