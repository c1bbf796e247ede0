//! Where the OpenCV camera driver's frames come from: the `FrameSource`
//! trait (read a frame, set and get a capture property) and its
//! implementation over OpenCV's `VideoCapture`, for a V4L2 device or a
//! video file. Tests plug a scripted source in through the same trait, so
//! everything above it (properties, conversion, the capture thread) runs
//! without a camera.

use opencv::core::Mat;
use opencv::prelude::*;
use opencv::videoio::{self, VideoCapture};
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// One grabbed image, as OpenCV decodes it: 8-bit BGR (or grey).
#[derive(Debug)]
pub struct Grab {
    pub image: Mat,
    /// The frame's number in its source, when the source is a file (so a
    /// replayed recording keeps its own frame numbers).
    pub position: Option<u64>,
}

/// A camera as the driver sees it. Properties are OpenCV's `CAP_PROP_*`
/// ids with the V4L2 backend's raw units (see `controls.rs`).
pub trait FrameSource: Send {
    /// Blocks until the next frame. An error means the source is gone (a
    /// camera unplugged, a file at its end): the driver drops it and opens
    /// it again.
    fn read(&mut self) -> Result<Grab, String>;

    /// Sets a property; false when the device refuses it.
    fn set(&mut self, prop: i32, value: f64) -> bool;

    /// A property's current value; `None` when the device has no such
    /// control.
    fn get(&self, prop: i32) -> Option<f64>;
}

/// What `port` names in a device entry.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Port {
    /// A V4L2 device node such as `/dev/video0` (a udev symlink is fine).
    Device(PathBuf),
    /// A V4L2 camera by number: `0` is `/dev/video0`.
    Index(i32),
    /// A recorded video, played at its own frame rate and from the start
    /// again when it ends.
    File(PathBuf),
}

impl Port {
    pub fn parse(text: &str) -> Result<Port, String> {
        let text = text.trim();
        if text.is_empty() {
            return Err("port is empty".into());
        }
        if text.bytes().all(|b| b.is_ascii_digit()) {
            return text
                .parse()
                .map(Port::Index)
                .map_err(|_| format!("camera number {text} is too large"));
        }
        if text.starts_with("/dev/") {
            return Ok(Port::Device(PathBuf::from(text)));
        }
        Ok(Port::File(PathBuf::from(text)))
    }

    fn is_camera(&self) -> bool {
        !matches!(self, Port::File(_))
    }
}

impl fmt::Display for Port {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Port::Device(p) | Port::File(p) => write!(f, "{}", p.display()),
            Port::Index(i) => write!(f, "/dev/video{i}"),
        }
    }
}

/// `VideoCapture` behind `FrameSource`.
pub struct CaptureSource {
    capture: VideoCapture,
    /// Only the V4L2 backend maps our properties onto device controls; a
    /// file's backend answers 0 for any of them, which is not a control.
    controls: bool,
    is_file: bool,
    /// A file is played at its recorded rate, as a camera would deliver it.
    frame_interval: Option<Duration>,
    next_due: Instant,
}

impl fmt::Debug for CaptureSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CaptureSource")
            .field("controls", &self.controls)
            .field("is_file", &self.is_file)
            .field("frame_interval", &self.frame_interval)
            .finish_non_exhaustive()
    }
}

fn cv(e: opencv::Error) -> String {
    e.message
}

fn exists(path: &Path, what: &str) -> Result<(), String> {
    if path.exists() {
        Ok(())
    } else {
        Err(format!("{} does not exist ({what})", path.display()))
    }
}

impl CaptureSource {
    /// Opens `port`, asking a camera for `width` x `height` (V4L2 picks the
    /// nearest mode it has; the driver scales or refuses what arrives).
    pub fn open(port: &Port, width: u32, height: u32) -> Result<CaptureSource, String> {
        // Checking the node first keeps the reopen loop quiet while a USB
        // camera is unplugged (OpenCV would log a warning every second).
        let capture = match port {
            Port::Device(path) => {
                exists(path, "is the camera plugged in?")?;
                VideoCapture::from_file(path, videoio::CAP_V4L2).map_err(cv)?
            }
            Port::Index(i) => {
                exists(
                    Path::new(&format!("/dev/video{i}")),
                    "is the camera plugged in?",
                )?;
                VideoCapture::new(*i, videoio::CAP_V4L2).map_err(cv)?
            }
            Port::File(path) => {
                exists(path, "no such video file")?;
                VideoCapture::from_file(path, videoio::CAP_ANY).map_err(cv)?
            }
        };
        if !capture.is_opened().map_err(cv)? {
            return Err(format!("OpenCV could not open {port}"));
        }
        let backend = capture.get_backend_name().unwrap_or_default();
        let mut source = CaptureSource {
            controls: backend == "V4L2",
            is_file: !port.is_camera(),
            frame_interval: None,
            next_due: Instant::now(),
            capture,
        };
        if port.is_camera() {
            // Best effort: the size that arrives is checked frame by frame.
            let _ = source
                .capture
                .set(videoio::CAP_PROP_FRAME_WIDTH, f64::from(width));
            let _ = source
                .capture
                .set(videoio::CAP_PROP_FRAME_HEIGHT, f64::from(height));
            // Raw V4L2 units whatever OPENCV_VIDEOIO_V4L_RANGE_NORMALIZED says.
            let _ = source.capture.set(videoio::CAP_PROP_MODE, 0.0);
        } else {
            let fps = source.capture.get(videoio::CAP_PROP_FPS).unwrap_or(0.0);
            let fps = if fps.is_finite() && (0.5..=240.0).contains(&fps) {
                fps
            } else {
                30.0
            };
            source.frame_interval = Some(Duration::from_secs_f64(1.0 / fps));
        }
        tracing::info!(target: "camera", %port, %backend, "opened");
        Ok(source)
    }
}

impl FrameSource for CaptureSource {
    fn read(&mut self) -> Result<Grab, String> {
        if let Some(interval) = self.frame_interval {
            let now = Instant::now();
            if self.next_due > now {
                std::thread::sleep(self.next_due - now);
            }
            // Late frames are not made up for: no bursts after a stall.
            self.next_due = self.next_due.max(now) + interval;
        }
        let mut image = Mat::default();
        let got = self.capture.read(&mut image).map_err(cv)?;
        if !got || image.empty() {
            return Err(if self.is_file {
                "end of the video file".into()
            } else {
                "no frame from the device".into()
            });
        }
        let position = if self.is_file {
            // POS_FRAMES is the frame that comes next.
            let next = self
                .capture
                .get(videoio::CAP_PROP_POS_FRAMES)
                .unwrap_or(0.0);
            Some((next - 1.0).max(0.0).round() as u64)
        } else {
            None
        };
        Ok(Grab { image, position })
    }

    fn set(&mut self, prop: i32, value: f64) -> bool {
        self.controls && self.capture.set(prop, value).unwrap_or(false)
    }

    fn get(&self, prop: i32) -> Option<f64> {
        if !self.controls {
            return None;
        }
        // The V4L2 backend answers -1 for a control the device lacks; none
        // of the controls we use has negative values.
        self.capture.get(prop).ok().filter(|v| *v >= 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ports_name_devices_numbers_and_files() {
        assert_eq!(
            Port::parse("/dev/video0"),
            Ok(Port::Device("/dev/video0".into()))
        );
        assert_eq!(Port::parse(" 2 "), Ok(Port::Index(2)));
        assert_eq!(Port::Index(2).to_string(), "/dev/video2");
        assert_eq!(
            Port::parse("runs/cam.avi"),
            Ok(Port::File("runs/cam.avi".into()))
        );
        assert!(Port::parse("").unwrap_err().contains("empty"));
        assert!(Port::parse("99999999999")
            .unwrap_err()
            .contains("too large"));
    }

    #[test]
    fn a_missing_device_or_file_is_named() {
        let e = CaptureSource::open(&Port::Device("/dev/video-nope".into()), 640, 480).unwrap_err();
        assert!(e.contains("/dev/video-nope does not exist"), "{e}");
        let e =
            CaptureSource::open(&Port::File("/nonexistent/cam.avi".into()), 640, 480).unwrap_err();
        assert!(
            e.contains("/nonexistent/cam.avi") && e.contains("no such video file"),
            "{e}"
        );
    }
}
