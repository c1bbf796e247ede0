//! The `opencv` blobfinder camera (cargo feature `opencv`): a V4L2 camera,
//! or a recorded video file, read through `opencv::videoio` and handed to
//! the vision pipeline (`vision::CameraBlobfinder`) as RGB8 `Frame`s at
//! the configured size. The thesis's `opencv_blob` driver did the same
//! through Player.
//!
//! The grab never blocks the control loop: a thread reads the camera and
//! keeps the newest frame; `capture()` takes it or answers `Ok(None)`. A
//! read failure, or no frame for `stale_after` (2 s), is an error, so the
//! blobfinder shows failed and the controller degrades (thesis 3.2.3); the
//! thread opens the camera again every `reopen_every` (1 s) and frames heal
//! the device by themselves. Camera controls (gain, exposure, white-balance
//! lock) from the active calibration profile are set through
//! `Camera::set_controls` and applied again after every reopen.
//!
//! `port` in the device entry is a V4L2 node (`/dev/video0`), a camera
//! number (`0`), or a video file (played at its own rate, from the start
//! again when it ends: a replay of a recorded run).

mod controls;
mod convert;
mod grabber;
mod source;
#[cfg(test)]
mod tests;

pub use controls::{
    EXPOSURE_APERTURE_PRIORITY, EXPOSURE_AUTO, EXPOSURE_MANUAL, EXPOSURE_UNITS_PER_MS,
};
pub use grabber::Opener;
pub use source::{CaptureSource, FrameSource, Grab, Port};

use crate::devices::{
    Camera, CameraControlSupport, CameraControls, DeviceError, DeviceErrorKind, Frame, MissionTime,
    Reading,
};
use crate::drivers::registry::DeviceEntry;
use grabber::{Grabber, Request, Shared};
use std::fmt;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The driver's clocks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaptureTiming {
    /// No frame for this long is a timeout (docs/devices.md: 2 s).
    pub stale_after: Duration,
    /// How often a lost camera is opened again.
    pub reopen_every: Duration,
    /// How long `set_controls` waits for the capture thread, which answers
    /// between frames (one frame time, normally). A longer wait is an
    /// error, and the controls are applied when the thread gets to them.
    pub controls_wait: Duration,
}

impl Default for CaptureTiming {
    fn default() -> Self {
        Self {
            stale_after: Duration::from_secs(2),
            reopen_every: Duration::from_secs(1),
            controls_wait: Duration::from_millis(250),
        }
    }
}

pub struct OpenCvCamera {
    label: String,
    timing: CaptureTiming,
    shared: Arc<Shared>,
    requests: Option<Sender<Request>>,
    thread: Option<JoinHandle<()>>,
}

impl fmt::Debug for OpenCvCamera {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("OpenCvCamera")
            .field("port", &self.label)
            .field("timing", &self.timing)
            .finish_non_exhaustive()
    }
}

fn config_error(message: String) -> DeviceError {
    DeviceError::new("camera", DeviceErrorKind::Fault, message)
}

impl OpenCvCamera {
    /// Opens the camera a device entry names, for frames of `width` x
    /// `height` (the config's `[vision]` size). Fails when it cannot be
    /// opened now; once open, losing it is a run-time failure it recovers
    /// from.
    pub fn open(entry: &DeviceEntry, width: u32, height: u32) -> Result<OpenCvCamera, DeviceError> {
        let text = entry.port.as_deref().ok_or_else(|| {
            config_error(
                "devices.blobfinder.port: the opencv driver needs a port \
                 (/dev/videoN, a camera number or a video file)"
                    .into(),
            )
        })?;
        let port =
            Port::parse(text).map_err(|e| config_error(format!("devices.blobfinder.port: {e}")))?;
        let label = port.to_string();
        let opener: Opener = Box::new(move || {
            CaptureSource::open(&port, width, height).map(|s| Box::new(s) as Box<dyn FrameSource>)
        });
        Self::from_source(&label, width, height, CaptureTiming::default(), opener)
    }

    /// The driver over any frame source: `opener` is called now and again
    /// after every loss. `label` names the camera in errors.
    pub fn from_source(
        label: &str,
        width: u32,
        height: u32,
        timing: CaptureTiming,
        mut opener: Opener,
    ) -> Result<OpenCvCamera, DeviceError> {
        if width == 0 || height == 0 {
            return Err(config_error(format!(
                "{label}: frame size {width}x{height} is empty"
            )));
        }
        let first = opener().map_err(|e| {
            DeviceError::new("camera", DeviceErrorKind::Io, format!("{label}: {e}"))
        })?;
        let shared = Arc::new(Shared::new(controls::probe(first.as_ref())));
        let (tx, rx) = mpsc::channel();
        let grabber = Grabber {
            label: label.to_string(),
            width,
            height,
            timing,
            opener,
            shared: shared.clone(),
            requests: rx,
        };
        let thread = std::thread::Builder::new()
            .name("camera".into())
            .spawn(move || grabber.run(first))
            .map_err(|e| {
                DeviceError::new(
                    "camera",
                    DeviceErrorKind::Fault,
                    format!("{label}: cannot start the capture thread: {e}"),
                )
            })?;
        Ok(OpenCvCamera {
            label: label.to_string(),
            timing,
            shared,
            requests: Some(tx),
            thread: Some(thread),
        })
    }

    /// The port, as errors name it.
    pub fn label(&self) -> &str {
        &self.label
    }
}

impl Camera for OpenCvCamera {
    fn capture(&mut self, now: MissionTime) -> Result<Option<Reading<Frame>>, DeviceError> {
        let mut st = self.shared.lock();
        if let Some((frame, at)) = st.newest.take() {
            let age = at.elapsed();
            // A frame left untaken past the timeout says nothing about now.
            if age <= self.timing.stale_after {
                return Ok(Some(Reading::valid(frame, now - age.as_secs_f64())));
            }
        }
        if let Some(e) = &st.error {
            return Err(e.clone());
        }
        let silent = st.last_frame_at.elapsed();
        if silent > self.timing.stale_after {
            return Err(DeviceError::new(
                "camera",
                DeviceErrorKind::Timeout,
                format!("{}: no frame for {:.1} s", self.label, silent.as_secs_f64()),
            ));
        }
        Ok(None)
    }

    fn supported_controls(&self) -> CameraControlSupport {
        self.shared.lock().support
    }

    fn set_controls(&mut self, controls: &CameraControls) -> Result<(), DeviceError> {
        // Bad values are refused here, without waiting for the thread.
        controls::check(controls, self.supported_controls())?;
        let stopped = || {
            DeviceError::new(
                "camera",
                DeviceErrorKind::Fault,
                format!("{}: the capture thread has stopped", self.label),
            )
        };
        let (tx, rx) = mpsc::channel();
        self.requests
            .as_ref()
            .ok_or_else(stopped)?
            .send(Request::SetControls(*controls, tx))
            .map_err(|_| stopped())?;
        match rx.recv_timeout(self.timing.controls_wait) {
            Ok(result) => result,
            Err(RecvTimeoutError::Timeout) => Err(DeviceError::new(
                "camera",
                DeviceErrorKind::Timeout,
                format!(
                    "{}: the camera did not take the controls within {} ms (busy reading); \
                     they are applied when it does",
                    self.label,
                    self.timing.controls_wait.as_millis()
                ),
            )),
            Err(RecvTimeoutError::Disconnected) => Err(stopped()),
        }
    }
}

impl Drop for OpenCvCamera {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        // Closing the channel wakes the thread if it waits to reopen.
        self.requests = None;
        let Some(thread) = self.thread.take() else {
            return;
        };
        // It stops after the read in progress; a device hung inside a read
        // must not hang the caller, so wait a little and then let it go.
        let deadline = Instant::now() + Duration::from_secs(1);
        while !thread.is_finished() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(5));
        }
        if thread.is_finished() {
            let _ = thread.join();
        } else {
            tracing::warn!(target: "camera", port = %self.label, "capture thread still in a read; left to finish");
        }
    }
}
