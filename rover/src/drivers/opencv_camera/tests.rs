//! The OpenCV camera driver without a camera: a fake V4L2 device behind
//! `FrameSource` drives the property handling and the capture thread
//! (loss, silence, recovery), and frames rendered by the simulator go
//! through a real MJPEG video file, `VideoCapture` and `CameraBlobfinder`.

use super::controls::{self, EXPOSURE_APERTURE_PRIORITY, EXPOSURE_AUTO, EXPOSURE_MANUAL};
use super::convert::testing::to_bgr;
use super::*;
use crate::devices::{Blobfinder, Device as RobotDevice, DeviceKind, DeviceStatus, Robot};
use crate::sim::{render_scene, RenderTruth, SceneSetup};
use crate::vision::{sample_patch, CameraBlobfinder, ChannelMargin, VisionConfig};
use opencv::core::Mat;
use opencv::videoio::{
    CAP_PROP_AUTO_EXPOSURE, CAP_PROP_AUTO_WB, CAP_PROP_EXPOSURE, CAP_PROP_GAIN, CAP_PROP_MODE,
};
use std::collections::{BTreeMap, BTreeSet};
use std::sync::Mutex;

// ---------------------------------------------------------------- the fake

/// One V4L2 control: its raw value and range (or menu entries).
#[derive(Debug, Clone)]
struct Control {
    value: f64,
    min: f64,
    max: f64,
    menu: Option<Vec<f64>>,
}

impl Control {
    fn range(value: f64, min: f64, max: f64) -> Self {
        Self {
            value,
            min,
            max,
            menu: None,
        }
    }

    fn menu(value: f64, entries: &[f64]) -> Self {
        Self {
            value,
            min: 0.0,
            max: 3.0,
            menu: Some(entries.to_vec()),
        }
    }
}

/// What the fake camera is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Streaming,
    /// Every read blocks (a camera that stopped sending).
    Stalled,
    /// Unplugged: reads fail and opening fails.
    Gone,
}

/// A webcam as OpenCV's V4L2 backend presents it: controls in raw units,
/// the normalised mode for `CAP_PROP_MODE` = 1 (GAIN and EXPOSURE mapped
/// from [0, 1] onto their range), and every accepted write logged.
#[derive(Debug)]
struct Device {
    mode: Mode,
    in_stall: bool,
    opens: usize,
    normalised_mode: bool,
    normalised: bool,
    controls: BTreeMap<i32, Control>,
    refuse: BTreeSet<i32>,
    log: Vec<(i32, f64)>,
    image: Mat,
}

/// A UVC webcam's controls as a freshly plugged one has them.
fn webcam_controls() -> BTreeMap<i32, Control> {
    BTreeMap::from([
        (CAP_PROP_GAIN, Control::range(100.0, 0.0, 255.0)),
        (CAP_PROP_EXPOSURE, Control::range(156.0, 1.0, 5000.0)),
        (
            CAP_PROP_AUTO_EXPOSURE,
            Control::menu(EXPOSURE_APERTURE_PRIORITY, &[1.0, 3.0]),
        ),
        (CAP_PROP_AUTO_WB, Control::range(1.0, 0.0, 1.0)),
    ])
}

impl Device {
    fn webcam(image: Mat) -> Self {
        Self {
            mode: Mode::Streaming,
            in_stall: false,
            opens: 0,
            normalised_mode: true,
            normalised: false,
            controls: webcam_controls(),
            refuse: BTreeSet::new(),
            log: Vec::new(),
            image,
        }
    }

    fn set(&mut self, prop: i32, value: f64) -> bool {
        if prop == CAP_PROP_MODE {
            if !self.normalised_mode {
                return false;
            }
            self.normalised = value != 0.0;
            self.log.push((prop, value));
            return true;
        }
        if self.refuse.contains(&prop) {
            return false;
        }
        let normalised = self.normalised && matches!(prop, CAP_PROP_GAIN | CAP_PROP_EXPOSURE);
        let Some(c) = self.controls.get_mut(&prop) else {
            return false;
        };
        let raw = if normalised {
            (value * (c.max - c.min) + c.min).round()
        } else {
            value.round()
        };
        let ok = match &c.menu {
            Some(entries) => entries.contains(&raw),
            None => (c.min..=c.max).contains(&raw),
        };
        if ok {
            c.value = raw;
            self.log.push((prop, raw));
        }
        ok
    }
}

type SharedDevice = Arc<Mutex<Device>>;

fn dev(d: &SharedDevice) -> std::sync::MutexGuard<'_, Device> {
    d.lock().expect("device lock")
}

struct FakeSource(SharedDevice);

impl FrameSource for FakeSource {
    fn read(&mut self) -> Result<Grab, String> {
        loop {
            let mode = dev(&self.0).mode;
            match mode {
                Mode::Streaming => {
                    dev(&self.0).in_stall = false;
                    // About a frame time, so the thread does not spin.
                    std::thread::sleep(Duration::from_millis(5));
                    let image = dev(&self.0).image.clone();
                    return Ok(Grab {
                        image,
                        position: None,
                    });
                }
                Mode::Stalled => {
                    dev(&self.0).in_stall = true;
                    std::thread::sleep(Duration::from_millis(5));
                }
                Mode::Gone => return Err("device unplugged".into()),
            }
        }
    }

    fn set(&mut self, prop: i32, value: f64) -> bool {
        dev(&self.0).set(prop, value)
    }

    fn get(&self, prop: i32) -> Option<f64> {
        dev(&self.0).controls.get(&prop).map(|c| c.value)
    }
}

/// Opens the fake: fails while it is gone; a reopened camera has its
/// controls back at their defaults, as a replugged one would.
fn fake_opener(device: &SharedDevice) -> Opener {
    let device = device.clone();
    Box::new(move || {
        let mut d = dev(&device);
        if d.mode == Mode::Gone {
            return Err("no such device".into());
        }
        if d.opens > 0 {
            d.controls = webcam_controls();
        }
        d.opens += 1;
        drop(d);
        Ok(Box::new(FakeSource(device.clone())) as Box<dyn FrameSource>)
    })
}

fn quick() -> CaptureTiming {
    CaptureTiming {
        stale_after: Duration::from_millis(300),
        reopen_every: Duration::from_millis(50),
        // Generous: a loaded machine must not turn a success into a timeout.
        controls_wait: Duration::from_secs(10),
    }
}

fn fake_camera(image: Mat, timing: CaptureTiming) -> (OpenCvCamera, SharedDevice) {
    let device = Arc::new(Mutex::new(Device::webcam(image)));
    let cam =
        OpenCvCamera::from_source("fake0", 640, 480, timing, fake_opener(&device)).expect("opens");
    (cam, device)
}

/// Calls `capture` until `done` says so; the deadline only guards against a
/// hang, it is not what is tested.
fn poll<T>(
    cam: &mut OpenCvCamera,
    mut done: impl FnMut(Result<Option<Reading<Frame>>, DeviceError>) -> Option<T>,
) -> T {
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut now = 0.0;
    loop {
        now += 0.01;
        if let Some(v) = done(cam.capture(now)) {
            return v;
        }
        assert!(
            Instant::now() < deadline,
            "timed out waiting for the camera"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn wait_for(what: &str, mut cond: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while !cond() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn chute_scene() -> SceneSetup {
    SceneSetup::default().with_cansat_at(6.0, 0.0)
}

fn rendered() -> Frame {
    render_scene(&chute_scene(), 0, 1).0
}

// ------------------------------------------------- properties (no thread)

fn profile(gain: Option<f64>, exposure_ms: Option<f64>, lock: Option<bool>) -> CameraControls {
    CameraControls {
        gain,
        exposure_ms,
        white_balance_lock: lock,
    }
}

#[test]
fn a_profile_sets_gain_exposure_and_white_balance_in_v4l2_units() {
    let d = Arc::new(Mutex::new(Device::webcam(Mat::default())));
    let mut src = FakeSource(d.clone());
    let support = controls::probe(&src);
    assert!(support.gain && support.exposure && support.white_balance_lock);

    controls::apply(&mut src, &profile(Some(0.5), Some(20.0), Some(true))).expect("applies");
    // Gain as a fraction of the 0..255 range, through the normalised mode
    // and back to raw; manual exposure before its value (20 ms = 200 x
    // 100 us); white balance locked = auto white balance off.
    assert_eq!(
        dev(&d).log,
        vec![
            (CAP_PROP_MODE, 1.0),
            (CAP_PROP_GAIN, 128.0),
            (CAP_PROP_MODE, 0.0),
            (CAP_PROP_AUTO_EXPOSURE, EXPOSURE_MANUAL),
            (CAP_PROP_EXPOSURE, 200.0),
            (CAP_PROP_AUTO_WB, 0.0),
        ]
    );
    assert!(!dev(&d).normalised);

    // A profile without exposure gives it back to the camera, and an
    // unlocked white balance turns auto white balance on; gain stays.
    dev(&d).log.clear();
    controls::apply(&mut src, &profile(None, None, Some(false))).expect("applies");
    assert_eq!(
        dev(&d).log,
        vec![
            (CAP_PROP_AUTO_EXPOSURE, EXPOSURE_APERTURE_PRIORITY),
            (CAP_PROP_AUTO_WB, 1.0),
        ]
    );
    assert_eq!(dev(&d).controls[&CAP_PROP_GAIN].value, 128.0);
}

#[test]
fn a_sensor_without_aperture_priority_gets_full_auto_exposure() {
    let d = Arc::new(Mutex::new(Device::webcam(Mat::default())));
    dev(&d).controls.insert(
        CAP_PROP_AUTO_EXPOSURE,
        Control::menu(EXPOSURE_MANUAL, &[0.0, 1.0]),
    );
    let mut src = FakeSource(d.clone());
    controls::apply(&mut src, &CameraControls::default()).expect("applies");
    assert_eq!(dev(&d).log, vec![(CAP_PROP_AUTO_EXPOSURE, EXPOSURE_AUTO)]);

    // Without the auto/manual menu the exposure is always manual: its
    // value is written directly and "auto" has nothing to do.
    dev(&d).controls.remove(&CAP_PROP_AUTO_EXPOSURE);
    dev(&d).log.clear();
    controls::apply(&mut src, &profile(None, Some(8.0), None)).expect("applies");
    controls::apply(&mut src, &CameraControls::default()).expect("applies");
    assert_eq!(dev(&d).log, vec![(CAP_PROP_EXPOSURE, 80.0)]);
}

#[test]
fn a_control_the_device_refuses_is_named() {
    let d = Arc::new(Mutex::new(Device::webcam(Mat::default())));
    let mut src = FakeSource(d.clone());
    // 900 ms is 9000 units, beyond this camera's 5000.
    let e = controls::apply(&mut src, &profile(None, Some(900.0), None)).unwrap_err();
    assert_eq!(e.kind(), DeviceErrorKind::Fault);
    assert!(e.message.contains("refused exposure_ms = 900"), "{e}");

    dev(&d).refuse.insert(CAP_PROP_GAIN);
    let e = controls::apply(&mut src, &profile(Some(0.3), None, Some(true))).unwrap_err();
    assert!(e.message.contains("refused gain = 0.3"), "{e}");
    // Nothing after the refused control was touched, and the device is
    // back in raw units.
    assert!(!dev(&d).log.iter().any(|(p, _)| *p == CAP_PROP_AUTO_WB));
    assert!(!dev(&d).normalised);

    dev(&d).refuse = BTreeSet::from([CAP_PROP_AUTO_WB]);
    let e = controls::apply(&mut src, &profile(None, None, Some(true))).unwrap_err();
    assert!(e.message.contains("white_balance_lock = true"), "{e}");

    dev(&d).refuse = BTreeSet::from([CAP_PROP_AUTO_EXPOSURE]);
    let e = controls::apply(&mut src, &profile(None, Some(10.0), None)).unwrap_err();
    assert!(e.message.contains("manual exposure"), "{e}");
    let e = controls::apply(&mut src, &CameraControls::default()).unwrap_err();
    assert!(e.message.contains("auto exposure"), "{e}");

    // A backend without the normalised mode cannot take a gain fraction.
    dev(&d).refuse.clear();
    dev(&d).normalised_mode = false;
    let e = controls::apply(&mut src, &profile(Some(0.5), None, None)).unwrap_err();
    assert!(
        e.message.contains("gain") && e.message.contains("fraction"),
        "{e}"
    );
}

#[test]
fn missing_controls_and_bad_values_are_refused_before_anything_is_set() {
    let d = Arc::new(Mutex::new(Device::webcam(Mat::default())));
    dev(&d).controls.remove(&CAP_PROP_AUTO_WB);
    dev(&d).controls.remove(&CAP_PROP_GAIN);
    let mut src = FakeSource(d.clone());
    let support = controls::probe(&src);
    assert!(!support.gain && support.exposure && !support.white_balance_lock);

    let e = controls::apply(&mut src, &profile(Some(0.5), Some(10.0), Some(true))).unwrap_err();
    assert!(
        e.message
            .contains("this camera has no gain, white_balance_lock control"),
        "{e}"
    );
    let e = controls::apply(&mut src, &profile(None, Some(-3.0), None)).unwrap_err();
    assert!(e.message.starts_with("exposure_ms: must be"), "{e}");
    assert!(dev(&d).log.is_empty(), "{:?}", dev(&d).log);
}

// ------------------------------------------------------ the capture thread

#[test]
fn frames_arrive_as_rgb_at_the_configured_size() {
    let frame = rendered();
    let (mut cam, _d) = fake_camera(to_bgr(&frame), CaptureTiming::default());
    let got = poll(&mut cam, |r| r.ok().flatten());
    assert!(got.valid);
    assert_eq!(got.value.pixels(), frame.pixels(), "BGR came back as RGB");
    // Taken once: the next capture is the next frame or nothing.
    let next = cam.capture(100.0).expect("no error");
    assert!(next.is_none_or(|r| r.value.index > got.value.index));

    // A camera that can only do 1280x960 is scaled to 640x480.
    let big = Frame::filled(1280, 960, [240, 110, 40], 0);
    let (mut cam, _d) = fake_camera(to_bgr(&big), CaptureTiming::default());
    let got = poll(&mut cam, |r| r.ok().flatten());
    assert_eq!((got.value.width(), got.value.height()), (640, 480));
    assert_eq!(got.value.get(320, 240), Some([240, 110, 40]));

    // One with another shape is refused, naming both sizes.
    let wide = Frame::filled(1280, 720, [240, 110, 40], 0);
    let (mut cam, _d) = fake_camera(to_bgr(&wide), CaptureTiming::default());
    let e = poll(&mut cam, |r| r.err());
    assert_eq!(e.kind(), DeviceErrorKind::Protocol);
    assert!(
        e.message.contains("fake0")
            && e.message.contains("1280x720")
            && e.message.contains("640x480"),
        "{e}"
    );
}

#[test]
fn a_camera_that_disappears_fails_and_comes_back_with_its_controls() {
    let (mut cam, d) = fake_camera(to_bgr(&rendered()), quick());
    assert!(cam.supported_controls().gain);
    cam.set_controls(&profile(Some(0.25), Some(5.0), Some(true)))
        .expect("the camera takes the profile");
    assert_eq!(dev(&d).controls[&CAP_PROP_GAIN].value, 64.0);
    poll(&mut cam, |r| r.ok().flatten());

    dev(&d).mode = Mode::Gone;
    let e = poll(&mut cam, |r| r.err());
    assert_eq!(e.kind(), DeviceErrorKind::Io);
    assert!(e.message.contains("fake0: device unplugged"), "{e}");
    // While it is gone it keeps failing (reopen attempts included) and
    // says so to a new profile, which it keeps for later.
    let e = poll(&mut cam, |r| {
        r.err().filter(|e| e.message.contains("cannot reopen"))
    });
    assert!(e.message.contains("no such device"), "{e}");
    let e = cam
        .set_controls(&profile(Some(0.5), Some(5.0), Some(true)))
        .unwrap_err();
    assert!(e.message.contains("not open"), "{e}");

    dev(&d).mode = Mode::Streaming;
    poll(&mut cam, |r| r.ok().flatten());
    assert!(dev(&d).opens >= 2);
    // The replugged camera had forgotten everything; the newest profile
    // is back on it.
    let c = dev(&d).controls.clone();
    assert_eq!(c[&CAP_PROP_GAIN].value, 128.0);
    assert_eq!(c[&CAP_PROP_AUTO_EXPOSURE].value, EXPOSURE_MANUAL);
    assert_eq!(c[&CAP_PROP_EXPOSURE].value, 50.0);
    assert_eq!(c[&CAP_PROP_AUTO_WB].value, 0.0);
}

#[test]
fn a_silent_camera_times_out_and_a_busy_one_takes_controls_later() {
    let timing = CaptureTiming {
        controls_wait: Duration::from_millis(50),
        ..quick()
    };
    let (mut cam, d) = fake_camera(to_bgr(&rendered()), timing);
    poll(&mut cam, |r| r.ok().flatten());
    dev(&d).mode = Mode::Stalled;
    let e = poll(&mut cam, |r| r.err());
    assert_eq!(e.kind(), DeviceErrorKind::Timeout);
    assert!(e.message.contains("fake0: no frame for"), "{e}");

    // The thread is inside a read: the controls wait for it.
    wait_for("the stall", || dev(&d).in_stall);
    let e = cam
        .set_controls(&profile(Some(1.0), None, None))
        .unwrap_err();
    assert_eq!(e.kind(), DeviceErrorKind::Timeout);
    assert!(e.message.contains("applied when it does"), "{e}");
    // Bad values do not wait at all.
    let e = cam
        .set_controls(&profile(Some(2.0), None, None))
        .unwrap_err();
    assert!(e.message.starts_with("gain: must be"), "{e}");

    dev(&d).mode = Mode::Streaming;
    poll(&mut cam, |r| r.ok().flatten());
    wait_for("the late controls", || {
        dev(&d).controls[&CAP_PROP_GAIN].value == 255.0
    });
}

#[test]
fn the_robot_shows_the_blobfinder_failed_while_the_camera_is_gone() {
    let (cam, d) = fake_camera(to_bgr(&rendered()), quick());
    let mut robot = Robot::default().with(RobotDevice::Blobfinder(Box::new(
        CameraBlobfinder::new(Box::new(cam), VisionConfig::default()).expect("config"),
    )));
    robot.want_blobfinder(true);
    let mut now = 0.0;
    let mut status_after = |robot: &mut Robot, want: DeviceStatus| {
        wait_for(&format!("blobfinder {want:?}"), || {
            now += 0.1;
            let sensors = robot.sense(now);
            let h = robot.health(now);
            let bf = h
                .iter()
                .find(|h| h.kind == DeviceKind::Blobfinder)
                .expect("listed");
            if bf.status == want && want == DeviceStatus::Ok {
                // Healthy means blobs: the parachute, seen through the fake.
                return sensors.blobs.is_some_and(|b| b.value.blobs.len() == 1);
            }
            bf.status == want
        });
    };
    status_after(&mut robot, DeviceStatus::Ok);
    dev(&d).mode = Mode::Gone;
    status_after(&mut robot, DeviceStatus::Failed);
    assert!(robot.has_failed(DeviceKind::Blobfinder));
    dev(&d).mode = Mode::Streaming;
    status_after(&mut robot, DeviceStatus::Ok);
    assert!(!robot.has_failed(DeviceKind::Blobfinder));
}

// ------------------------------------------------------- a real video file

/// A directory under the system's temp dir, removed on drop.
struct TempDir(std::path::PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let p = std::env::temp_dir().join(format!("comeback-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("temp dir");
        Self(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A device entry as a config file gives it.
fn entry(port: Option<&str>) -> DeviceEntry {
    let port = port.map(|p| format!("port = {p:?}\n")).unwrap_or_default();
    toml::from_str(&format!("driver = \"opencv\"\n{port}")).expect("device entry")
}

const FRAMES: u64 = 30;

/// Frame k: the parachute 7 m away, swept from 40 degrees left of the
/// heading to 40 degrees right (out of view at both ends of a 60 degree
/// camera).
fn sweep(k: u64) -> (Frame, RenderTruth) {
    let right = -40.0 + 80.0 * k as f64 / (FRAMES - 1) as f64;
    let scene = SceneSetup::default().with_cansat_at(7.0, right.to_radians());
    render_scene(&scene, k, 5)
}

/// Passes frames through and remembers the index of the last one.
struct Tap(OpenCvCamera, Arc<Mutex<Option<u64>>>);

impl Camera for Tap {
    fn capture(&mut self, now: MissionTime) -> Result<Option<Reading<Frame>>, DeviceError> {
        let r = self.0.capture(now)?;
        if let Some(f) = &r {
            *self.1.lock().expect("tap") = Some(f.value.index);
        }
        Ok(r)
    }
}

#[test]
fn rendered_frames_through_an_mjpeg_file_find_the_parachute() {
    use opencv::videoio::{VideoWriter, VideoWriterTrait, VideoWriterTraitConst};

    let dir = TempDir::new("opencv-video");
    let path = dir.0.join("sweep.avi");
    let truths: Vec<RenderTruth> = {
        // OpenCV's own AVI/MJPEG writer: no FFmpeg needed. Quality 90, as
        // a webcam's MJPEG stream.
        let fourcc = VideoWriter::fourcc('M', 'J', 'P', 'G').expect("fourcc");
        let mut w = VideoWriter::new_with_backend(
            path.to_str().expect("utf-8 path"),
            opencv::videoio::CAP_OPENCV_MJPEG,
            fourcc,
            15.0,
            opencv::core::Size::new(640, 480),
            true,
        )
        .expect("writer");
        assert!(w.is_opened().expect("writer state"));
        assert!(w
            .set(opencv::videoio::VIDEOWRITER_PROP_QUALITY, 90.0)
            .expect("quality"));
        (0..FRAMES)
            .map(|k| {
                let (frame, truth) = sweep(k);
                w.write(&to_bgr(&frame)).expect("write");
                truth
            })
            .collect()
    };

    // The vision as configs/opencv_blob.toml has it, calibrated on a
    // decoded frame as the team calibrates through the camera.
    let margin = ChannelMargin {
        sigmas: 3.0,
        min_half_width: 0.06,
    };
    let mut vision = VisionConfig {
        ignore_above_row: Some(95),
        margin_r: margin,
        margin_g: margin,
        ..VisionConfig::default()
    };
    let mut cam =
        OpenCvCamera::open(&entry(path.to_str()), 640, 480).expect("the video file opens");
    assert_eq!(cam.label(), path.to_str().expect("utf-8"));
    // A file has no camera controls.
    assert_eq!(cam.supported_controls(), CameraControlSupport::default());
    let first = poll(&mut cam, |r| r.ok().flatten());
    vision.reference = Some(sample_patch(&first.value, &vision));

    let last = Arc::new(Mutex::new(None));
    let mut bf = CameraBlobfinder::new(Box::new(Tap(cam, last.clone())), vision).expect("config");
    // Every frame once at least (the file plays again after its end, so a
    // frame missed on a busy machine comes round again).
    let mut seen = BTreeMap::new();
    let deadline = Instant::now() + Duration::from_secs(120);
    let mut now = 0.0;
    while seen.len() < FRAMES as usize {
        assert!(
            Instant::now() < deadline,
            "timed out waiting for every frame: saw only {:?}",
            seen.keys()
        );
        now += 0.002;
        if let Ok(Some(r)) = bf.read(now) {
            let index = last.lock().expect("tap").expect("a frame came through");
            seen.entry(index).or_insert(r.value);
        }
        std::thread::sleep(Duration::from_millis(2));
    }

    let mut with_chute = 0;
    for (k, blobs) in &seen {
        let truth = &truths[*k as usize];
        let area = f64::from(truth.parachute_area_px);
        // Tolerances: JPEG at quality 90 with half-resolution colour
        // blurs the canopy's outline by about a pixel. The canopy here is
        // 900 to 3000 px with a perimeter near 3.5 sqrt(area), so a
        // one-pixel band is 6% to 12% of it; the detector loses part of that band
        // (1% to 4% measured), evenly all round, so the centroid stays
        // within a fraction of a pixel. 8% and 1 px leave room for the
        // renderer's noise. A sliver at the edge of the view (under 300 px)
        // is mostly outline and is not held to them. With nothing in view
        // there must be nothing.
        if truth.parachute_area_px == 0 {
            assert!(blobs.blobs.is_empty(), "frame {k}: {:?}", blobs.blobs);
            continue;
        }
        if area < 300.0 {
            continue;
        }
        with_chute += 1;
        let blob = blobs
            .blobs
            .first()
            .unwrap_or_else(|| panic!("frame {k}: no blob, truth {truth:?}"));
        let (tx, ty) = truth.parachute_centroid.expect("centroid");
        let err = (blob.centroid_x - tx).hypot(blob.centroid_y - ty);
        let area_err = (f64::from(blob.area) - area).abs() / area;
        assert!(err <= 1.0, "frame {k}: centroid off by {err:.2} px");
        assert!(
            area_err <= 0.08,
            "frame {k}: area {} vs truth {area} ({:.1}%)",
            blob.area,
            area_err * 100.0
        );
    }
    assert!(
        with_chute >= 20,
        "only {with_chute} frames with the parachute"
    );
    assert!(
        seen.keys()
            .any(|k| truths[*k as usize].parachute_area_px == 0),
        "the sweep leaves the view"
    );
}

#[test]
fn bad_ports_and_files_are_refused_by_name() {
    let e = OpenCvCamera::open(&entry(None), 640, 480).unwrap_err();
    assert!(e.message.contains("devices.blobfinder.port"), "{e}");
    let e = OpenCvCamera::open(&entry(Some("  ")), 640, 480).unwrap_err();
    assert!(e.message.contains("port is empty"), "{e}");
    let e = OpenCvCamera::open(&entry(Some("/nonexistent/run.avi")), 640, 480).unwrap_err();
    assert_eq!(e.kind(), DeviceErrorKind::Io);
    assert!(e.message.contains("/nonexistent/run.avi"), "{e}");
    let e = OpenCvCamera::open(&entry(Some("/dev/video-none")), 640, 480).unwrap_err();
    assert!(e.message.contains("plugged in"), "{e}");

    let dir = TempDir::new("opencv-notvideo");
    let text = dir.0.join("notes.avi");
    std::fs::write(&text, "not a video").expect("write");
    let e = OpenCvCamera::open(&entry(text.to_str()), 640, 480).unwrap_err();
    assert!(e.message.contains("could not open"), "{e}");
}
