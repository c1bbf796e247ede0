//! The vision pipeline on frames the simulated camera renders, checked
//! against the renderer's own truth: across the day's light, with sensor
//! noise, JPEG compression, a white-balance shift, the hills distractor and
//! the arm in view. The centroid must be within 2 px and the area within
//! 5% of the truth, and the distractor never taken for the parachute.

use rover::devices::Frame;
use rover::sim::{render_scene, ArmInView, LightingParams, RenderTruth, SceneSetup};
use rover::vision::{sample_patch, ChannelMargin, Detector, VisionConfig};

/// The rover's vision as configured in configs/ (horizon at row ~91,
/// chromaticity windows at least 0.06 wide either side).
fn vision() -> VisionConfig {
    let margin = ChannelMargin {
        sigmas: 3.0,
        min_half_width: 0.06,
    };
    VisionConfig {
        ignore_above_row: Some(95),
        margin_r: margin,
        margin_g: margin,
        ..VisionConfig::default()
    }
}

fn light(elevation: f64, azimuth: f64) -> LightingParams {
    LightingParams {
        sun_elevation_deg: elevation,
        sun_azimuth_deg: azimuth,
    }
}

/// Calibrates the patch in clean light, as the team does before a run.
fn calibrated(scene: &SceneSetup) -> VisionConfig {
    let clean = SceneSetup {
        camera: scene.camera,
        lighting: scene.lighting,
        ..SceneSetup::default()
    };
    let (frame, _) = render_scene(&clean, 0, 99);
    let mut cfg = vision();
    cfg.reference = Some(sample_patch(&frame, &cfg));
    cfg
}

fn check(label: &str, frame: &Frame, truth: &RenderTruth, cfg: VisionConfig) {
    let mut det = Detector::new(cfg).expect("valid config");
    let d = det.detect(frame).unwrap_or_else(|e| panic!("{label}: {e}"));
    let blob = d
        .blobs
        .blobs
        .first()
        .unwrap_or_else(|| panic!("{label}: no blob (truth {truth:?})"));
    let (tx, ty) = truth.parachute_centroid.expect("parachute in view");
    let area = f64::from(truth.parachute_area_px);
    let err = (blob.centroid_x - tx).hypot(blob.centroid_y - ty);
    let area_err = (f64::from(blob.area) - area).abs() / area;
    assert!(err <= 2.0, "{label}: centroid off by {err:.2} px");
    assert!(
        area_err <= 0.05,
        "{label}: area {} vs truth {area} ({:.1}%)",
        blob.area,
        area_err * 100.0
    );
    for b in &d.blobs.blobs {
        assert!(
            b.centroid_y > truth.horizon_row,
            "{label}: a blob above the horizon was reported: {b:?}"
        );
    }
}

fn scene(distance: f64, right_deg: f64, lighting: LightingParams) -> SceneSetup {
    SceneSetup {
        lighting,
        ..SceneSetup::default()
    }
    .with_cansat_at(distance, right_deg.to_radians())
}

#[test]
fn detection_holds_from_morning_to_late_afternoon() {
    for (name, l) in [
        ("morning", light(12.0, 80.0)),
        ("mid-morning", light(35.0, 110.0)),
        ("noon", light(72.0, 180.0)),
        ("afternoon", light(40.0, 240.0)),
        ("late afternoon", light(12.0, 280.0)),
    ] {
        for (d, right) in [(4.0, 0.0), (8.0, 12.0), (12.0, -18.0)] {
            let s = scene(d, right, l);
            let (frame, truth) = render_scene(&s, 3, 7);
            check(&format!("{name} at {d} m"), &frame, &truth, calibrated(&s));
        }
    }
}

#[test]
fn detection_survives_noise_jpeg_and_white_balance() {
    let mut s = scene(6.0, 8.0, light(30.0, 120.0));
    s.camera.noise_sigma = 8.0;
    let (frame, truth) = render_scene(&s, 5, 11);
    check("sensor noise sigma 8", &frame, &truth, calibrated(&s));

    // JPEG at quality 90, as a webcam's MJPEG stream would deliver it.
    let s = scene(6.0, 8.0, light(30.0, 120.0));
    let (frame, truth) = render_scene(&s, 5, 11);
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90)
        .encode(
            frame.pixels(),
            frame.width(),
            frame.height(),
            image::ExtendedColorType::Rgb8,
        )
        .expect("encodes");
    let decoded = image::load_from_memory_with_format(&jpeg, image::ImageFormat::Jpeg)
        .expect("decodes")
        .to_rgb8();
    let jpeg_frame = Frame::from_rgb(
        frame.width(),
        frame.height(),
        decoded.into_raw(),
        frame.index,
    )
    .expect("same size");
    check("JPEG q90", &jpeg_frame, &truth, calibrated(&s));

    // A camera whose white balance drifted: red up, blue down. The patch
    // drifts the same way, so the adaptive thresholds follow.
    let mut shifted = frame.clone();
    for px in shifted.pixels_mut().chunks_mut(3) {
        px[0] = (f64::from(px[0]) * 1.12).min(255.0) as u8;
        px[2] = (f64::from(px[2]) * 0.85) as u8;
    }
    check("white-balance shift", &shifted, &truth, calibrated(&s));
}

#[test]
fn the_hills_distractor_is_never_the_target_and_the_arm_does_not_hide_the_chute() {
    let mut s = scene(7.0, 0.0, light(30.0, 120.0));
    s.options.hill_blob = true;
    // The rover faces east (bearing 90): the hill blob a little to its left.
    s.options.hill_blob_bearing_deg = 80.0;
    let (frame, truth) = render_scene(&s, 1, 3);
    assert!(
        truth.hill_blob_rect.is_some_and(|r| !r.is_empty()),
        "the distractor is in view: {truth:?}"
    );
    check("hills distractor", &frame, &truth, calibrated(&s));

    let mut s = scene(7.0, 10.0, light(30.0, 120.0));
    s.options.arm_in_view = ArmInView::Always;
    let (frame, truth) = render_scene(&s, 1, 3);
    assert!(truth.arm_rect.is_some(), "the arm is in view");
    check("arm in view", &frame, &truth, calibrated(&s));
}

#[test]
fn a_shaded_patch_falls_back_to_the_calibrated_reference() {
    // The sun behind the rover (it faces east) lights the patch's face; the
    // shadow takes that away.
    let mut s = scene(6.0, 0.0, light(30.0, 270.0));
    s.options.patch_shadow = true;
    let (frame, truth) = render_scene(&s, 2, 5);
    let mut det = Detector::new(calibrated(&s)).expect("config");
    let d = det.detect(&frame).expect("detects");
    assert!(d.fallback, "the shadow is noticed");
    check("shaded patch", &frame, &truth, calibrated(&s));
}
