//! The capture thread: it owns the `FrameSource` (OpenCV's `VideoCapture`
//! is not shared between threads), reads frame after frame, and keeps only
//! the newest, converted, for `capture()` to take. A read failure marks
//! the camera failed and drops the source; it is opened again every
//! `reopen_every` until it answers, and the last accepted controls are
//! applied again each time (a camera plugged back in has forgotten them).
//! Control requests arrive on a channel and are answered between frames.

use super::controls;
use super::convert::to_frame;
use super::source::FrameSource;
use super::CaptureTiming;
use crate::devices::{CameraControlSupport, CameraControls, DeviceError, DeviceErrorKind, Frame};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::sync::{Mutex, MutexGuard};
use std::time::Instant;

/// Opens (or reopens) the camera.
pub type Opener = Box<dyn FnMut() -> Result<Box<dyn FrameSource>, String> + Send>;

/// What the capture thread and the driver share.
#[derive(Debug)]
pub struct Shared {
    state: Mutex<State>,
    pub stop: AtomicBool,
}

#[derive(Debug)]
pub struct State {
    /// The newest frame not yet taken, with when it was grabbed.
    pub newest: Option<(Frame, Instant)>,
    /// When the last good frame arrived (the open, before the first one).
    pub last_frame_at: Instant,
    /// Why the camera is failed now; cleared by the next good frame.
    pub error: Option<DeviceError>,
    /// The controls of the device as last opened.
    pub support: CameraControlSupport,
}

impl Shared {
    pub fn new(support: CameraControlSupport) -> Self {
        Self {
            state: Mutex::new(State {
                newest: None,
                last_frame_at: Instant::now(),
                error: None,
                support,
            }),
            stop: AtomicBool::new(false),
        }
    }

    /// The state; a panic elsewhere while it was held does not stop the
    /// driver (every update leaves it consistent).
    pub fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

pub enum Request {
    SetControls(CameraControls, Sender<Result<(), DeviceError>>),
}

pub struct Grabber {
    pub label: String,
    pub width: u32,
    pub height: u32,
    pub timing: CaptureTiming,
    pub opener: Opener,
    pub shared: std::sync::Arc<Shared>,
    pub requests: Receiver<Request>,
}

fn io(label: &str, message: String) -> DeviceError {
    DeviceError::new("camera", DeviceErrorKind::Io, format!("{label}: {message}"))
}

impl Grabber {
    pub fn run(mut self, first: Box<dyn FrameSource>) {
        let mut source = Some(first);
        // The controls to apply again after a reopen: the last ones accepted.
        let mut wanted: Option<CameraControls> = None;
        let mut grabbed: u64 = 0;
        let mut next_open = Instant::now();
        while !self.shared.stop.load(Ordering::Relaxed) {
            loop {
                match self.requests.try_recv() {
                    Ok(r) => self.answer(r, source.as_deref_mut(), &mut wanted),
                    Err(std::sync::mpsc::TryRecvError::Empty) => break,
                    // The driver is gone: so is the reason to capture.
                    Err(std::sync::mpsc::TryRecvError::Disconnected) => return,
                }
            }
            match source.as_mut() {
                Some(src) => match src.read() {
                    Ok(grab) => {
                        let index = grab.position.unwrap_or(grabbed);
                        grabbed += 1;
                        let converted = to_frame(&grab.image, self.width, self.height, index);
                        let now = Instant::now();
                        let mut st = self.shared.lock();
                        match converted {
                            Ok(frame) => {
                                if st.error.is_some() {
                                    tracing::info!(target: "camera", port = %self.label, "frames again");
                                }
                                st.newest = Some((frame, now));
                                st.last_frame_at = now;
                                st.error = None;
                            }
                            Err(message) => {
                                let e = DeviceError::new(
                                    "camera",
                                    DeviceErrorKind::Protocol,
                                    format!("{}: {message}", self.label),
                                );
                                if st.error.as_ref() != Some(&e) {
                                    tracing::warn!(target: "camera", error = %e, "frame refused");
                                }
                                st.error = Some(e);
                            }
                        }
                    }
                    Err(message) => {
                        let e = io(&self.label, message);
                        tracing::warn!(target: "camera", error = %e, "camera lost; reopening");
                        self.shared.lock().error = Some(e);
                        source = None;
                        next_open = Instant::now() + self.timing.reopen_every;
                    }
                },
                None => {
                    // Wait for the next attempt, answering requests meanwhile.
                    let now = Instant::now();
                    if now < next_open {
                        match self.requests.recv_timeout(next_open - now) {
                            Ok(r) => self.answer(r, None, &mut wanted),
                            Err(RecvTimeoutError::Timeout) => {}
                            Err(RecvTimeoutError::Disconnected) => return,
                        }
                        continue;
                    }
                    next_open = now + self.timing.reopen_every;
                    match (self.opener)() {
                        Ok(mut src) => {
                            if let Some(c) = &wanted {
                                if let Err(e) = controls::apply(src.as_mut(), c) {
                                    tracing::warn!(target: "camera", error = %e, "reopened, but the profile's controls did not apply");
                                }
                            }
                            let support = controls::probe(src.as_ref());
                            self.shared.lock().support = support;
                            tracing::info!(target: "camera", port = %self.label, "reopened");
                            source = Some(src);
                        }
                        Err(message) => {
                            self.shared.lock().error =
                                Some(io(&self.label, format!("cannot reopen: {message}")));
                        }
                    }
                }
            }
        }
    }

    fn answer(
        &self,
        request: Request,
        source: Option<&mut (dyn FrameSource + 'static)>,
        wanted: &mut Option<CameraControls>,
    ) {
        let Request::SetControls(c, reply) = request;
        let result = match source {
            Some(src) => {
                let r = controls::apply(src, &c);
                if r.is_ok() {
                    *wanted = Some(c);
                }
                r
            }
            None => {
                // Kept for when it comes back, if they make sense at all.
                let support = self.shared.lock().support;
                controls::check(&c, support).and_then(|()| {
                    *wanted = Some(c);
                    Err(io(
                        &self.label,
                        "the camera is not open; the controls are applied when it returns".into(),
                    ))
                })
            }
        };
        // The caller may have stopped waiting; the controls stand anyway.
        let _ = reply.send(result);
    }
}
