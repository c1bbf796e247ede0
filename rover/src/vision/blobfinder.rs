//! `CameraBlobfinder`: a camera plus the detector, seen by the controller
//! as one `Blobfinder` device. It captures only when asked, so the camera's
//! own rate decides when there is a fresh reading. It also takes new
//! calibrations (applied from the next frame, camera controls included),
//! keeps the last frame for a viewer while one watches, and summarises the
//! last detection for telemetry.

use super::calibration::{Calibration, CalibrationError, CalibrationState};
use super::config::VisionConfig;
use super::detector::{Detection, Detector};
use super::telemetry::{PatchTelemetry, VisionTelemetry};
use super::view::VisionView;
use super::VisionError;
use crate::devices::{
    BlobFrame, Blobfinder, Camera, CameraControls, DeviceError, DeviceErrorKind, MissionTime,
    Reading,
};
use std::fmt;
use std::sync::Arc;

pub struct CameraBlobfinder {
    camera: Box<dyn Camera>,
    detector: Detector,
    last: Option<Detection>,
    /// Mission time and index of the frame `last` came from.
    last_frame: Option<(MissionTime, u64)>,
    /// Someone watches: keep the mask and the frame of each detection.
    watched: bool,
    view: Option<VisionView>,
    /// The run record wants the next frame (`keep_frame`).
    keep_frame: bool,
    kept: Option<Arc<crate::devices::Frame>>,
    /// The camera controls last applied.
    controls: CameraControls,
    profile: Option<String>,
    revision: u64,
}

impl fmt::Debug for CameraBlobfinder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CameraBlobfinder")
            .field("detector", &self.detector)
            .field("last", &self.last)
            .field("watched", &self.watched)
            .field("profile", &self.profile)
            .finish_non_exhaustive()
    }
}

impl CameraBlobfinder {
    pub fn new(camera: Box<dyn Camera>, config: VisionConfig) -> Result<Self, VisionError> {
        Ok(Self {
            camera,
            detector: Detector::new(config)?,
            last: None,
            last_frame: None,
            watched: false,
            view: None,
            keep_frame: false,
            kept: None,
            controls: CameraControls::default(),
            profile: None,
            revision: 0,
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
        let keep_mask = self.detector.config().keep_mask;
        self.detector.set_config(VisionConfig {
            keep_mask,
            ..config
        })
    }

    /// Applies a calibration from the next frame on: the camera's controls
    /// first (a camera that refuses one leaves everything as it was), then
    /// the vision settings. `profile` names the profile it came from.
    pub fn apply_calibration(
        &mut self,
        calibration: &Calibration,
        profile: Option<String>,
    ) -> Result<(), CalibrationError> {
        let config =
            calibration.validate(self.detector.config(), self.camera.supported_controls())?;
        if calibration.camera != self.controls {
            self.camera
                .set_controls(&calibration.camera)
                .map_err(|e| CalibrationError {
                    field: "camera".into(),
                    message: e.to_string(),
                })?;
            self.controls = calibration.camera;
        }
        self.detector
            .set_config(config)
            .map_err(|e| CalibrationError {
                field: format!("vision.{}", e.field().unwrap_or_default()),
                message: e.to_string(),
            })?;
        self.profile = profile;
        self.revision += 1;
        tracing::info!(
            target: "vision",
            profile = self.profile.as_deref().unwrap_or(""),
            revision = self.revision,
            calibration = %serde_json::to_string(calibration).unwrap_or_default(),
            "calibration applied"
        );
        Ok(())
    }

    /// What the running detector uses, for the ground station.
    pub fn calibration_state(&self) -> CalibrationState {
        let cfg = self.detector.config();
        CalibrationState {
            calibration: Calibration {
                camera: self.controls,
                ..Calibration::of(cfg)
            },
            profile: self.profile.clone(),
            frame_width: cfg.frame_width,
            frame_height: cfg.frame_height,
            camera_controls: self.camera.supported_controls(),
            revision: self.revision,
            last_outcome: None,
        }
    }

    /// Starts or stops keeping each frame for a viewer (the mask costs a
    /// copy per frame, so it is kept only while someone watches).
    pub fn set_watched(&mut self, watched: bool) {
        if watched != self.watched {
            self.watched = watched;
            self.detector.set_keep_mask(watched);
            if !watched {
                self.view = None;
            }
        }
    }

    /// The last frame with its detection, once, if one came since the last call.
    pub fn take_view(&mut self) -> Option<VisionView> {
        self.view.take()
    }

    /// Keeps the next frame read for the run record (or stops keeping).
    pub fn keep_frame(&mut self, keep: bool) {
        self.keep_frame = keep;
        if !keep {
            self.kept = None;
        }
    }

    /// The frame kept for the record, once.
    pub fn take_kept_frame(&mut self) -> Option<Arc<crate::devices::Frame>> {
        self.kept.take()
    }

    /// The vision part of telemetry: the last frame's patch, drift,
    /// fallback, thresholds and blobs. `now` gives the frame's age.
    pub fn telemetry(&self, now: MissionTime) -> VisionTelemetry {
        let cfg = self.detector.config();
        let d = self.last.as_ref();
        VisionTelemetry {
            frame_index: self.last_frame.map(|(_, i)| i),
            age_s: self.last_frame.map(|(t, _)| now - t),
            patch: d.map(|d| PatchTelemetry {
                mean_r: d.patch.mean_r,
                mean_g: d.patch.mean_g,
                std_r: d.patch.std_r,
                std_g: d.patch.std_g,
                mean_sum: d.patch.mean_sum,
                valid_fraction: d.patch.valid_fraction(),
            }),
            drift: d.and_then(|d| d.drift),
            max_drift: cfg.max_patch_drift,
            fallback: d.is_some_and(|d| d.fallback),
            thresholds: d.and_then(|d| d.thresholds),
            blobs: d.map_or(0, |d| d.blobs.blobs.len()),
            largest_blob_area: d.and_then(|d| d.blobs.blobs.first().map(|b| b.area)),
            profile: self.profile.clone(),
        }
    }
}

impl Blobfinder for CameraBlobfinder {
    fn read(&mut self, now: MissionTime) -> Result<Option<Reading<BlobFrame>>, DeviceError> {
        // Camera errors pass through unchanged: the device tracker marks the
        // blobfinder failed, and the next frame that arrives heals it.
        let Some(Reading {
            value: frame,
            stamp,
            valid: frame_valid,
        }) = self.camera.capture(now)?
        else {
            return Ok(None);
        };
        let detection = crate::tick_budget::time(crate::tick_budget::Stage::Vision, || {
            self.detector.detect(&frame)
        })
        .map_err(|e| DeviceError::new("blobfinder", DeviceErrorKind::Protocol, e.to_string()))?;
        tracing::debug!(
            target: "vision",
            frame = frame.index,
            blobs = detection.blobs.blobs.len(),
            fallback = detection.fallback,
            "frame processed"
        );
        // Invalid when there were no thresholds at all: "saw nothing" and
        // "could not look" are different things for cameraAttract.
        let valid = frame_valid && detection.thresholds.is_some();
        let value = detection.blobs.clone();
        self.last_frame = Some((stamp, frame.index));
        let frame = Arc::new(frame);
        if self.keep_frame {
            self.kept = Some(Arc::clone(&frame));
        }
        if self.watched {
            let cfg = self.detector.config();
            self.view = Some(VisionView {
                stamp,
                frame,
                detection: detection.clone(),
                patch: cfg.patch,
                max_patch_drift: cfg.max_patch_drift,
                has_reference: cfg.reference.is_some(),
                profile: self.profile.clone(),
                revision: self.revision,
            });
        }
        self.last = Some(detection);
        Ok(Some(Reading {
            value,
            stamp,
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
        // Thresholds from the shaded patch: the parachute is not found,
        // only a speck of a few pixels at most (27 px on this frame; the
        // parachute has thousands).
        let (chute_area, chute_x, chute_y) = chute_truth();
        assert!(
            before.value.blobs.iter().all(|b| b.area * 20 < chute_area),
            "nothing near the parachute's {chute_area} px: {:?}",
            before.value.blobs
        );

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
        // The one blob is the parachute.
        let b = &after.value.blobs[0];
        assert!(
            (b.centroid_x - chute_x).abs() < 3.0 && (b.centroid_y - chute_y).abs() < 3.0,
            "{b:?} vs the parachute at ({chute_x:.1}, {chute_y:.1})"
        );
        assert!(bf.last_detection().unwrap().fallback);
    }

    /// A camera with a gain control that records what it was told.
    struct WithGain(
        Scripted,
        std::sync::Arc<std::sync::Mutex<Vec<CameraControls>>>,
    );

    impl Camera for WithGain {
        fn capture(&mut self, now: MissionTime) -> Result<Option<Reading<Frame>>, DeviceError> {
            self.0.capture(now)
        }
        fn supported_controls(&self) -> crate::devices::CameraControlSupport {
            crate::devices::CameraControlSupport {
                gain: true,
                ..Default::default()
            }
        }
        fn set_controls(&mut self, c: &CameraControls) -> Result<(), DeviceError> {
            self.1.lock().unwrap().push(*c);
            Ok(())
        }
    }

    #[test]
    fn a_watched_blobfinder_keeps_each_frame_with_its_mask_once() {
        let frame = render(&Scene::default());
        let script = VecDeque::from([
            Ok(Some(frame.clone())),
            Ok(Some(frame.clone())),
            Ok(Some(frame)),
        ]);
        let mut bf =
            CameraBlobfinder::new(Box::new(Scripted(script)), VisionConfig::default()).unwrap();
        bf.read(1.0).unwrap().unwrap();
        assert!(bf.take_view().is_none(), "nobody watches: nothing kept");
        assert!(bf.last_detection().unwrap().mask.is_none());
        bf.set_watched(true);
        bf.read(2.0).unwrap().unwrap();
        let v = bf.take_view().expect("a view");
        assert!(bf.take_view().is_none(), "each view once");
        assert_eq!(v.stamp, 1.95);
        assert_eq!(v.patch, VisionConfig::default().patch);
        let mask = v.detection.mask.as_ref().expect("mask kept for the viewer");
        let (area, _, _) = chute_truth();
        assert!(mask.count_ones().abs_diff(u64::from(area)) < u64::from(area) / 10);
        assert_eq!(v.frame.width(), 640);
        bf.set_watched(false);
        bf.read(3.0).unwrap().unwrap();
        assert!(bf.take_view().is_none());
        let t = bf.telemetry(3.5);
        assert_eq!(t.blobs, 1);
        assert_eq!(t.frame_index, Some(1));
        assert!((t.age_s.unwrap() - 0.55).abs() < 1e-9);
        assert!(!t.fallback && t.thresholds.is_some());
    }

    #[test]
    fn calibrations_set_camera_controls_and_refuse_what_the_camera_lacks() {
        let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let frame = render(&Scene::default());
        let script = Scripted(VecDeque::from([Ok(Some(frame.clone())), Ok(Some(frame))]));
        let mut bf = CameraBlobfinder::new(
            Box::new(WithGain(script, seen.clone())),
            VisionConfig::default(),
        )
        .unwrap();
        let before = bf.calibration_state();
        assert_eq!(before.revision, 0);
        assert!(before.camera_controls.gain && !before.camera_controls.exposure);

        let mut cal = before.calibration.clone();
        cal.camera.exposure_ms = Some(20.0);
        let e = bf.apply_calibration(&cal, None).unwrap_err();
        assert_eq!(e.field, "camera.exposure_ms");
        assert_eq!(bf.calibration_state(), before, "nothing changed");

        let (area, _, _) = chute_truth();
        let mut cal = before.calibration.clone();
        cal.camera.gain = Some(0.4);
        cal.vision.min_area = area + 100;
        bf.apply_calibration(&cal, Some("noon".into())).unwrap();
        assert_eq!(*seen.lock().unwrap(), [cal.camera]);
        let after = bf.calibration_state();
        assert_eq!(
            (after.revision, after.profile.as_deref()),
            (1, Some("noon"))
        );
        assert_eq!(after.calibration, cal);
        // From the next frame: the parachute is now too small to count.
        assert!(bf.read(1.0).unwrap().unwrap().value.blobs.is_empty());
        // The same controls again are not sent again.
        cal.vision.min_area = 20;
        bf.apply_calibration(&cal, None).unwrap();
        assert_eq!(seen.lock().unwrap().len(), 1);
        assert_eq!(bf.read(2.0).unwrap().unwrap().value.blobs.len(), 1);
        assert_eq!(bf.telemetry(2.0).profile, None);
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
