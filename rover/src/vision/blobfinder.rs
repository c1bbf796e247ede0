//! `CameraBlobfinder`: a camera plus the detector, seen by the controller
//! as one `Blobfinder` device. It captures only when asked, so the camera's
//! own rate decides when there is a fresh reading.

use super::config::VisionConfig;
use super::detector::{Detection, Detector};
use super::VisionError;
use crate::devices::{
    BlobFrame, Blobfinder, Camera, DeviceError, DeviceErrorKind, MissionTime, Reading,
};
use std::fmt;

pub struct CameraBlobfinder {
    camera: Box<dyn Camera>,
    detector: Detector,
    last: Option<Detection>,
}

impl fmt::Debug for CameraBlobfinder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CameraBlobfinder")
            .field("detector", &self.detector)
            .field("last", &self.last)
            .finish_non_exhaustive()
    }
}

impl CameraBlobfinder {
    pub fn new(camera: Box<dyn Camera>, config: VisionConfig) -> Result<Self, VisionError> {
        Ok(Self {
            camera,
            detector: Detector::new(config)?,
            last: None,
        })
    }

    /// The full result of the last processed frame (patch, thresholds,
    /// fallback) for telemetry and the calibration page.
    pub fn last_detection(&self) -> Option<&Detection> {
        self.last.as_ref()
    }

    pub fn config(&self) -> &VisionConfig {
        self.detector.config()
    }

    /// Applies a new configuration (e.g. a calibration) from the next frame
    /// on; an invalid one is refused and the old one stays.
    pub fn set_config(&mut self, config: VisionConfig) -> Result<(), VisionError> {
        self.detector.set_config(config)
    }
}

impl Blobfinder for CameraBlobfinder {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<BlobFrame>>, DeviceError> {
        // Camera errors pass through unchanged: the device tracker marks the
        // blobfinder failed, and the next frame that arrives heals it.
        let Some(frame) = self.camera.capture(now)? else {
            return Ok(None);
        };
        let detection = self.detector.detect(&frame.value).map_err(|e| {
            DeviceError::new("blobfinder", DeviceErrorKind::Protocol, e.to_string())
        })?;
        tracing::debug!(
            target: "vision",
            frame = frame.value.index,
            blobs = detection.blobs.blobs.len(),
            fallback = detection.fallback,
            "frame processed"
        );
        // Invalid when there were no thresholds at all: "saw nothing" and
        // "could not look" are different things for cameraAttract.
        let valid = frame.valid && detection.thresholds.is_some();
        let value = detection.blobs.clone();
        self.last = Some(detection);
        Ok(Some(Reading {
            value,
            stamp: frame.stamp,
            valid,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::Frame;
    use crate::vision::detector::testing::{chute_truth, render, Scene};
    use std::collections::VecDeque;

    /// A camera that plays a script: a frame, nothing, or an error per call.
    struct Scripted(VecDeque<Result<Option<Frame>, DeviceError>>);

    impl Camera for Scripted {
        fn capture(&mut self, now: MissionTime) -> Result<Option<Reading<Frame>>, DeviceError> {
            match self.0.pop_front() {
                Some(Ok(Some(f))) => Ok(Some(Reading::valid(f, now - 0.05))),
                Some(Ok(None)) | None => Ok(None),
                Some(Err(e)) => Err(e),
            }
        }
    }

    fn camera_error() -> DeviceError {
        DeviceError::new("camera", DeviceErrorKind::Timeout, "no frame for 2 s")
    }

    #[test]
    fn frames_become_blob_readings_and_errors_pass_through() {
        let frame = render(&Scene::default());
        let script = VecDeque::from([
            Ok(None),
            Ok(Some(frame.clone())),
            Err(camera_error()),
            Ok(Some(frame.clone())),
            Ok(Some(Frame::filled(320, 240, [0, 0, 0], 9))),
        ]);
        let mut bf =
            CameraBlobfinder::new(Box::new(Scripted(script)), VisionConfig::default()).unwrap();
        assert_eq!(bf.read(1.0).unwrap(), None);
        assert!(bf.last_detection().is_none());

        let r = bf.read(2.0).unwrap().unwrap();
        assert!(r.valid);
        assert_eq!(r.stamp, 1.95, "the frame's stamp, not the read time");
        let (area, _, _) = chute_truth();
        assert_eq!(r.value.blobs.len(), 1);
        assert!(r.value.blobs[0].area.abs_diff(area) < area / 20);
        assert_eq!(bf.last_detection().unwrap().blobs, r.value);

        let e = bf.read(3.0).unwrap_err();
        assert_eq!(e, camera_error());
        // Frames again: it recovers by itself.
        assert!(bf.read(4.0).unwrap().unwrap().valid);
        // A frame that does not fit the config is a protocol error, not a panic.
        let e = bf.read(5.0).unwrap_err();
        assert_eq!(e.kind(), DeviceErrorKind::Protocol);
        assert!(e.message.contains("320x240"), "{e}");
    }

    #[test]
    fn a_new_calibration_applies_from_the_next_frame() {
        let shaded = render(&Scene {
            patch_gains: [0.3, 0.35, 0.5],
            ..Scene::default()
        });
        let script = VecDeque::from([Ok(Some(shaded.clone())), Ok(Some(shaded))]);
        let mut bf =
            CameraBlobfinder::new(Box::new(Scripted(script)), VisionConfig::default()).unwrap();
        let before = bf.read(1.0).unwrap().unwrap();
        assert!(before.value.blobs.is_empty() || before.value.blobs[0].area < 100);

        let mut cfg = bf.config().clone();
        let noon = render(&Scene::default());
        cfg.reference = Some(crate::vision::sample_patch(&noon, &cfg));
        let mut bad = cfg.clone();
        bad.min_area = 0;
        assert_eq!(bf.set_config(bad).unwrap_err().field(), Some("min_area"));
        bf.set_config(cfg.clone()).unwrap();
        assert_eq!(bf.config(), &cfg);

        let after = bf.read(2.0).unwrap().unwrap();
        assert_eq!(after.value.blobs.len(), 1);
        assert!(bf.last_detection().unwrap().fallback);
    }

    #[test]
    fn an_unusable_patch_without_reference_is_an_invalid_reading() {
        let dark = render(&Scene {
            patch_gains: [0.02; 3],
            ..Scene::default()
        });
        let mut bf = CameraBlobfinder::new(
            Box::new(Scripted(VecDeque::from([Ok(Some(dark))]))),
            VisionConfig::default(),
        )
        .unwrap();
        let r = bf.read(1.0).unwrap().unwrap();
        assert!(!r.valid && r.value.blobs.is_empty());
    }
}
