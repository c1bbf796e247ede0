//! Renderer tests: determinism, geometry against the truth, lighting,
//! the sample patch and the failure options of thesis 4.2.

use super::*;
use crate::devices::Frame;
use crate::sim::scenario::ImageEdge;

const SEED: u64 = 11;

fn setup() -> SceneSetup {
    // Facing North, the sun behind the rover (south) and high: even light.
    SceneSetup {
        heading: std::f64::consts::FRAC_PI_2,
        lighting: LightingParams {
            sun_elevation_deg: 60.0,
            sun_azimuth_deg: 180.0,
        },
        ..SceneSetup::default()
    }
}

fn lit(el: f64, az: f64) -> LightingParams {
    LightingParams {
        sun_elevation_deg: el,
        sun_azimuth_deg: az,
    }
}

/// Mean (r, g, b) over a pixel rectangle.
fn mean(frame: &Frame, r: PixelRect) -> [f64; 3] {
    let mut sum = [0.0; 3];
    let mut n = 0.0;
    for y in r.y0..r.y1 {
        for x in r.x0..r.x1 {
            let p = frame.get(x, y).expect("inside");
            for k in 0..3 {
                sum[k] += p[k] as f64;
            }
            n += 1.0;
        }
    }
    sum.map(|s| s / n)
}

fn whole(frame: &Frame) -> PixelRect {
    PixelRect {
        x0: 0,
        y0: 0,
        x1: frame.width(),
        y1: frame.height(),
    }
}

fn chroma(c: [f64; 3]) -> f64 {
    c[0] / (c[0] + c[1] + c[2])
}

fn brightness(c: [f64; 3]) -> f64 {
    (c[0] + c[1] + c[2]) / 3.0
}

#[test]
fn same_seed_and_index_give_identical_bytes_and_other_indices_other_noise() {
    let s = setup().with_cansat_at(12.0, 0.1);
    let (a, ta) = render_scene(&s, 4, SEED);
    let (b, tb) = render_scene(&s, 4, SEED);
    assert_eq!(a.pixels(), b.pixels());
    assert_eq!(ta, tb);
    let (c, tc) = render_scene(&s, 5, SEED);
    assert_ne!(a.pixels(), c.pixels());
    // Only the noise differs: the truth is the same picture.
    assert_eq!(ta.parachute_area_px, tc.parachute_area_px);
    let (d, _) = render_scene(&s, 4, SEED + 1);
    assert_ne!(a.pixels(), d.pixels());
    // A reused renderer gives what a fresh one does, whatever came before.
    let mut r = Renderer::new(&s.camera, SEED);
    let _ = r.render(&s, 9);
    assert_eq!(r.render(&s, 4).0.pixels(), a.pixels());
    assert_eq!((a.width(), a.height(), a.index), (640, 480, 4));
}

/// Where the canopy's centre (at `z` above ground) projects, from first principles.
fn expected_column(s: &SceneSetup, distance: f64, right: f64, z: f64) -> f64 {
    let c = &s.camera;
    let f = 320.0 / (c.hfov_deg.to_radians() / 2.0).tan();
    let (st, ct) = c.tilt_deg.to_radians().sin_cos();
    let (fwd, lat) = (distance * right.cos(), distance * right.sin());
    let depth = fwd * ct + (c.mount_height_m - z) * st;
    319.5 + f * lat / depth
}

#[test]
fn parachute_centroid_follows_the_bearing_to_it() {
    let mut last = f64::NEG_INFINITY;
    for deg in [-25.0f64, -10.0, 0.0, 12.0, 24.0] {
        let s = setup().with_cansat_at(15.0, deg.to_radians());
        let (_, t) = render_scene(&s, 0, SEED);
        let (cx, cy) = t.parachute_centroid.expect("in view");
        let want = expected_column(&s, 15.0, deg.to_radians(), 0.12);
        assert!(
            (cx - want).abs() < 3.0,
            "{deg} deg: centroid {cx}, expected {want}"
        );
        assert!(cx > last);
        last = cx;
        // On the ground, below the horizon.
        assert!(cy > t.horizon_row, "{cy} vs horizon {}", t.horizon_row);
        let b = t.parachute_bbox.expect("bbox");
        assert!(b.x0 as f64 <= cx && cx < b.x1 as f64);
    }
}

#[test]
fn parachute_area_falls_with_distance() {
    let areas: Vec<u32> = [4.0, 8.0, 16.0, 32.0]
        .iter()
        .map(|&d| {
            render_scene(&setup().with_cansat_at(d, 0.0), 0, SEED)
                .1
                .parachute_area_px
        })
        .collect();
    assert!(areas.windows(2).all(|w| w[0] > w[1]), "{areas:?}");
    // Roughly 1 / d^2 once it is small in the frame.
    let ratio = areas[2] as f64 / areas[3] as f64;
    assert!((2.5..6.0).contains(&ratio), "{areas:?}");
}

#[test]
fn nothing_of_the_parachute_behind_or_beside_the_rover() {
    for deg in [180.0f64, 100.0, -120.0] {
        let s = setup().with_cansat_at(6.0, deg.to_radians());
        let (f, t) = render_scene(&s, 0, SEED);
        assert_eq!(t.parachute_area_px, 0, "{deg}");
        assert!(t.parachute_centroid.is_none() && t.parachute_bbox.is_none());
        // The picture is the empty lake bed, unless the heap's shadow
        // reaches into view (it does not from these places).
        assert_eq!(f.pixels(), render_scene(&setup(), 0, SEED).0.pixels());
    }
    // No CanSat on the ground at all.
    assert_eq!(render_scene(&setup(), 0, SEED).1.parachute_area_px, 0);
}

#[test]
fn the_cansat_beside_the_canopy_is_drawn_but_not_counted() {
    let mut s = setup().with_cansat_at(5.0, 0.0);
    // The canopy 0.8 m east of the CanSat: the can lies clear of it.
    s.options.chute_offset_m = 0.8;
    s.options.chute_offset_bearing_deg = 90.0;
    let (_, t) = render_scene(&s, 0, SEED);
    assert!(t.cansat_area_px > 20, "{t:?}");
    assert!(t.parachute_area_px > 500);
    let (cx, _) = t.parachute_centroid.expect("visible");
    assert!(cx > 330.0, "canopy to the right of the can: {cx}");
    // Under the canopy (the default), the can is hidden.
    let (_, under) = render_scene(&setup().with_cansat_at(5.0, 0.0), 0, SEED);
    assert_eq!(under.cansat_area_px, 0);
}

#[test]
fn horizon_row_follows_tilt_and_fov() {
    let mut s = setup();
    for (tilt, fov) in [(8.0, 60.0), (0.0, 60.0), (15.0, 90.0)] {
        s.camera.tilt_deg = tilt;
        s.camera.hfov_deg = fov;
        let (f, t) = render_scene(&s, 0, SEED);
        let focal = 320.0 / (fov / 2.0f64).to_radians().tan();
        let want = 239.5 - focal * tilt.to_radians().tan();
        assert!((t.horizon_row - want).abs() < 1e-9);
        // Sky above is bluer than the playa below.
        let row = |y: u32| {
            mean(
                &f,
                PixelRect {
                    x0: 0,
                    y0: y,
                    x1: 500,
                    y1: y + 1,
                },
            )
        };
        let (above, below) = (row(want as u32 - 12), row(want as u32 + 12));
        assert!(
            above[2] - above[0] > below[2] - below[0],
            "{above:?} {below:?}"
        );
    }
}

#[test]
fn hill_blob_is_above_the_horizon_orange_ish_and_not_parachute() {
    let mut s = setup().with_cansat_at(15.0, 0.2);
    let (_, plain) = render_scene(&s, 0, SEED);
    s.options.hill_blob = true;
    s.options.hill_blob_bearing_deg = 350.0; // 10 degrees left of North.
    let (f, t) = render_scene(&s, 0, SEED);
    let r = t.hill_blob_rect.expect("blob in view");
    assert!(
        (r.y1 as f64) <= t.horizon_row.ceil(),
        "{r:?} {}",
        t.horizon_row
    );
    assert!(((r.y1 - 1) as f64) < t.horizon_row);
    assert!(r.x1 < 320, "left of centre: {r:?}");
    let centre = PixelRect {
        x0: (r.x0 + r.x1) / 2 - 2,
        x1: (r.x0 + r.x1) / 2 + 2,
        y0: (r.y0 + r.y1) / 2,
        y1: (r.y0 + r.y1) / 2 + 1,
    };
    let c = mean(&f, centre);
    assert!(c[0] > c[1] + 20.0 && c[1] > c[2], "orange-ish {c:?}");
    assert_eq!(t.parachute_area_px, plain.parachute_area_px);
    assert_eq!(t.parachute_centroid, plain.parachute_centroid);
    // Behind the rover it is not drawn.
    s.options.hill_blob_bearing_deg = 180.0;
    assert!(render_scene(&s, 0, SEED).1.hill_blob_rect.is_none());
}

#[test]
fn patch_fills_its_rectangle() {
    let s = setup();
    let (f, t) = render_scene(&s, 0, SEED);
    let r = t.patch_rect;
    assert_eq!((r.x0, r.y0, r.x1, r.y1), (560, 400, 620, 460));
    let inside = mean(&f, r);
    assert!(chroma(inside) > 0.5, "orange {inside:?}");
    for outside in [
        PixelRect {
            x0: 550,
            x1: 558,
            y0: 410,
            y1: 450,
        },
        PixelRect {
            x0: 570,
            x1: 610,
            y0: 462,
            y1: 470,
        },
        PixelRect {
            x0: 570,
            x1: 610,
            y0: 390,
            y1: 398,
        },
    ] {
        let c = mean(&f, outside);
        assert!(chroma(c) < 0.4, "{outside:?} {c:?}");
    }
    // Another rectangle moves it.
    let mut s = setup();
    s.camera.patch_rect = [10, 20, 40, 60];
    let (f, t) = render_scene(&s, 0, SEED);
    assert_eq!(
        t.patch_rect,
        PixelRect {
            x0: 10,
            y0: 20,
            x1: 40,
            y1: 60
        }
    );
    assert!(chroma(mean(&f, t.patch_rect)) > 0.5);
}

#[test]
fn brightness_follows_the_sun_and_chromaticity_holds_in_even_light() {
    let scene = |l: LightingParams| {
        SceneSetup {
            lighting: l,
            ..setup()
        }
        .with_cansat_at(5.0, 0.0)
    };
    let mean_of = |l: LightingParams| {
        brightness(mean(
            &render_scene(&scene(l), 0, SEED).0,
            whole(&render_scene(&scene(l), 0, SEED).0),
        ))
    };
    let morning = mean_of(lit(12.0, 85.0));
    let noon = mean_of(lit(70.0, 180.0));
    let late = mean_of(lit(5.0, 280.0));
    assert!(
        noon > morning + 30.0 && morning > late + 5.0,
        "{morning} {noon} {late}"
    );

    // Even light: the sun high behind the rover lights patch and canopy alike.
    for l in [lit(60.0, 180.0), lit(45.0, 200.0)] {
        let (f, t) = render_scene(&scene(l), 0, SEED);
        let (cx, cy) = t.parachute_centroid.expect("visible");
        let window = PixelRect {
            x0: cx as u32 - 3,
            x1: cx as u32 + 3,
            y0: cy as u32 - 3,
            y1: cy as u32 + 3,
        };
        let (chute, patch) = (mean(&f, window), mean(&f, t.patch_rect));
        assert!(
            (chroma(chute) - chroma(patch)).abs() < 0.03,
            "{chute:?} {patch:?}"
        );
    }
    // Directional light: with a low sun the patch (its own fixed normal) and
    // the canopy's visible side no longer get the same light.
    let ratio = |l: LightingParams| {
        let (f, t) = render_scene(&scene(l), 0, SEED);
        let (cx, cy) = t.parachute_centroid.expect("visible");
        let window = PixelRect {
            x0: cx as u32 - 3,
            x1: cx as u32 + 3,
            y0: cy as u32 - 3,
            y1: cy as u32 + 3,
        };
        brightness(mean(&f, t.patch_rect)) / brightness(mean(&f, window))
    };
    let even = ratio(lit(60.0, 180.0));
    // Low sun straight behind: full on the upright patch, grazing on the
    // heap lying on the ground, so the patch looks much brighter.
    let low = ratio(lit(8.0, 180.0));
    assert!(low / even > 1.15, "{low} vs {even}");
}

#[test]
fn patch_shadow_darkens_and_blues_the_patch() {
    let mut s = setup();
    let (f, t) = render_scene(&s, 0, SEED);
    s.options.patch_shadow = true;
    let (g, u) = render_scene(&s, 0, SEED);
    assert!(u.patch_shadowed && !t.patch_shadowed);
    let (sun, shade) = (mean(&f, t.patch_rect), mean(&g, u.patch_rect));
    assert!(
        brightness(shade) < 0.6 * brightness(sun),
        "{sun:?} {shade:?}"
    );
    let blue = |c: [f64; 3]| c[2] / (c[0] + c[1] + c[2]);
    assert!(blue(shade) > blue(sun), "{sun:?} {shade:?}");
}

#[test]
fn the_arm_comes_into_view_as_configured_and_hides_what_is_behind() {
    let mut s = setup().with_cansat_at(15.0, 0.0);
    let (_, clear) = render_scene(&s, 0, SEED);
    assert!(clear.arm_rect.is_none());
    s.options.arm_in_view = ArmInView::Always;
    let (f, t) = render_scene(&s, 0, SEED);
    let r = t.arm_rect.expect("arm");
    assert_eq!(r.y0, 0);
    let c = mean(
        &f,
        PixelRect {
            x0: r.x0 + 30,
            x1: r.x0 + 36,
            y0: 10,
            y1: 40,
        },
    );
    assert!((c[0] - c[2]).abs() < 15.0, "grey {c:?}");
    assert!(
        t.parachute_area_px < clear.parachute_area_px,
        "the arm covers part of it"
    );
    s.options.arm_edge = ImageEdge::Bottom;
    assert_eq!(render_scene(&s, 0, SEED).1.arm_rect.expect("arm").y1, 480);
    s.options.arm_in_view = ArmInView::Wind;
    s.wind_mps = 3.0;
    assert!(render_scene(&s, 0, SEED).1.arm_rect.is_none());
    s.wind_mps = 7.5;
    assert!(render_scene(&s, 0, SEED).1.arm_rect.is_some());
}

#[test]
fn other_sizes_render_and_odd_widths_work() {
    let mut s = setup().with_cansat_at(6.0, 0.0);
    s.camera.width = 161;
    s.camera.height = 121;
    s.camera.patch_rect = [140, 100, 155, 115];
    let (f, t) = render_scene(&s, 0, SEED);
    assert_eq!((f.width(), f.height()), (161, 121));
    assert!(t.parachute_area_px > 10);
    let (cx, _) = t.parachute_centroid.expect("visible");
    assert!((cx - 80.0).abs() < 3.0, "{cx}");
}
