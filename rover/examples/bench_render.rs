//! Render cost of the simulated camera: one reused `Renderer` (as the sim
//! camera uses it) renders each case 200 times. One JSON line per case:
//! `width`, `height` (the camera's own size), `ms_per_frame`, `peer_ms` and
//! `ratio` against the least any per-pixel renderer does (filling a frame
//! from a per-pixel hash, measured in the same run), and `share_of_tick`,
//! the frame's cost over the control tick of `configs/blob.toml` (the sim
//! renders a frame on each tick the camera is wanted).
//!
//! `cargo run --release -p rover --example bench_render`

use rover::controller::config::RoverConfig;
use rover::sim::{ArmInView, CameraOptions, LightingParams, Renderer, SceneSetup};
use std::path::PathBuf;
use std::time::Instant;

const FRAMES: u64 = 200;

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(path)
}

/// Milliseconds per frame of filling `width`×`height` RGB bytes from a
/// per-pixel hash: the floor under any renderer that computes each pixel.
fn hash_fill_ms(width: usize, height: usize) -> f64 {
    let start = Instant::now();
    let mut sum = 0u64;
    for i in 0..FRAMES {
        let mut px = vec![0u8; width * height * 3];
        for (k, p) in px.iter_mut().enumerate() {
            let mut z = (k as u64) ^ i.wrapping_mul(0x9E37_79B9_7F4A_7C15);
            z = (z ^ (z >> 31)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            *p = (z >> 56) as u8;
        }
        sum += u64::from(std::hint::black_box(px)[7]);
    }
    std::hint::black_box(sum);
    start.elapsed().as_secs_f64() * 1000.0 / FRAMES as f64
}

fn main() {
    let config = RoverConfig::load(&repo("configs/blob.toml")).expect("configs/blob.toml");
    let tick_ms = 1000.0 / config.controller.tick_hz;
    let light = |el: f64, az: f64| LightingParams {
        sun_elevation_deg: el,
        sun_azimuth_deg: az,
    };
    let base = SceneSetup {
        heading: 90f64.to_radians(),
        ..SceneSetup::default()
    }
    .with_cansat_at(20.0, 0.5);
    let with = |options: CameraOptions| SceneSetup {
        options,
        ..base.clone()
    };
    let cases: Vec<(&str, SceneSetup)> = vec![
        (
            "noon",
            SceneSetup {
                lighting: light(70.0, 180.0),
                ..base.clone()
            },
        ),
        (
            "late_afternoon",
            SceneSetup {
                lighting: light(8.0, 280.0),
                ..base.clone()
            },
        ),
        ("near", base.clone().with_cansat_at(4.0, 0.1)),
        (
            "hill_blob",
            with(CameraOptions {
                hill_blob: true,
                ..CameraOptions::default()
            }),
        ),
        (
            "arm",
            with(CameraOptions {
                arm_in_view: ArmInView::Always,
                ..CameraOptions::default()
            }),
        ),
    ];
    for (name, scene) in &cases {
        let (w, h) = (scene.camera.width, scene.camera.height);
        let peer_ms = hash_fill_ms(w as usize, h as usize);
        let mut r = Renderer::new(&scene.camera, 1);
        // One frame first: the renderer's buffers, not the timing.
        std::hint::black_box(r.render(scene, 0));
        let start = Instant::now();
        let mut check = 0u64;
        for i in 1..=FRAMES {
            let (frame, _) = r.render(scene, i);
            check += u64::from(frame.pixels()[0]);
        }
        let ms = start.elapsed().as_secs_f64() * 1000.0 / FRAMES as f64;
        println!(
            "{}",
            serde_json::json!({
                "bench": "render_frame",
                "case": name,
                "width": w,
                "height": h,
                "frames": FRAMES,
                "ms_per_frame": (ms * 1e3).round() / 1e3,
                "peer": "hash_fill",
                "peer_ms": (peer_ms * 1e3).round() / 1e3,
                "ratio": (ms / peer_ms * 1e2).round() / 1e2,
                "tick_ms": tick_ms,
                "share_of_tick": (ms / tick_ms * 1e3).round() / 1e3,
                "check": check,
            })
        );
    }
}
