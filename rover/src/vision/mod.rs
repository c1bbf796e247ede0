//! Colour-blob detection of the orange parachute with the adaptive sample
//! patch (thesis 3.1): a piece of the parachute fabric sits in a fixed
//! corner of the view, and its colour sets the thresholds for every frame,
//! so they follow the light. Chromaticity makes the box independent of
//! brightness; a drift check against a calibration reference catches the
//! failure the thesis saw (4.2: a shadow on the patch only) and falls back
//! to the reference; a row limit keeps the hills out.
//!
//! Pipeline per frame (`Detector::detect`): patch statistics → drift check →
//! thresholds → segmentation into a bit mask → 3x3 morphology → connected
//! components → area filter → blobs, largest first. `CameraBlobfinder` puts
//! a camera in front of it and is a `devices::Blobfinder`; a `Calibration`
//! (the calibration page's settings and profiles) retunes it while it runs,
//! and a `VisionView` is one frame as a watcher sees it.

mod blobfinder;
mod calibration;
mod config;
mod detector;
mod label;
mod morphology;
mod patch;
mod segment;
mod shared_blobfinder;
pub mod telemetry;
mod threshold;
mod view;

pub use blobfinder::CameraBlobfinder;
pub use calibration::{
    Calibration, CalibrationError, CalibrationOutcome, CalibrationState, VisionSettings,
};
pub use config::{ChannelMargin, Morphology, Rect, VisionConfig};
pub use detector::{Detection, Detector};
pub use label::{Component, Labeler};
pub use morphology::Morphologist;
pub use patch::{drift, predict, sample as sample_patch, PatchStats};
pub use segment::{Mask, Segmenter};
pub use shared_blobfinder::SharedCameraBlobfinder;
pub use threshold::Thresholds;
pub use view::VisionView;

/// What can go wrong in vision: a bad configuration (naming the field) or
/// a frame that does not fit it. Never a panic.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum VisionError {
    #[error("vision config: {field}: {message}")]
    Config { field: String, message: String },
    #[error("vision config: {message}")]
    Parse { message: String },
    #[error("frame is {got_width}x{got_height} but the vision config is for {width}x{height}")]
    FrameSize {
        width: u32,
        height: u32,
        got_width: u32,
        got_height: u32,
    },
}

impl VisionError {
    /// The config field at fault, if this is a config error.
    pub fn field(&self) -> Option<&str> {
        match self {
            VisionError::Config { field, .. } => Some(field),
            _ => None,
        }
    }
}
