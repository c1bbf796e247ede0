//! `SharedCameraBlobfinder`: our camera blobfinder with two owners. The
//! `Robot` reads it as a `devices::Blobfinder` each tick; the run loop holds
//! the other handle to calibrate it, show its frames and report its
//! telemetry. Both live on the control loop's thread, one after the other,
//! so the lock is never contended; it only makes the sharing safe.

use super::CameraBlobfinder;
use crate::devices::{BlobFrame, Blobfinder, DeviceError, MissionTime, Reading};
use std::sync::{Arc, Mutex, MutexGuard};

#[derive(Clone)]
pub struct SharedCameraBlobfinder(Arc<Mutex<CameraBlobfinder>>);

impl SharedCameraBlobfinder {
    pub fn new(blobfinder: CameraBlobfinder) -> Self {
        Self(Arc::new(Mutex::new(blobfinder)))
    }

    /// The blobfinder, for one step between two reads. A panic while it was
    /// held leaves its state as it was; the loop goes on with it.
    pub fn lock(&self) -> MutexGuard<'_, CameraBlobfinder> {
        self.0
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

impl std::fmt::Debug for SharedCameraBlobfinder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SharedCameraBlobfinder")
    }
}

impl Blobfinder for SharedCameraBlobfinder {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<BlobFrame>>, DeviceError> {
        self.lock().read(now)
    }
}
