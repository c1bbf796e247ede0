//! Renders the simulated camera's view of a landed parachute under a few
//! lighting conditions and failure options, writes them as PPM files into a
//! directory (default `frames/`) for eyeballing, and prints the render time
//! per frame as one JSON object per line.
//!
//! `cargo run --release -p rover --example render_frames -- [dir]`

use rover::sim::{render_scene, ArmInView, LightingParams, Renderer, SceneSetup};
use std::io::Write;
use std::time::Instant;

fn main() -> std::io::Result<()> {
    let dir = std::env::args().nth(1).unwrap_or_else(|| "frames".into());
    std::fs::create_dir_all(&dir)?;
    let base = SceneSetup {
        heading: 90f64.to_radians(),
        ..SceneSetup::default()
    }
    .with_cansat_at(20.0, -30f64.to_radians() * 0.5);
    let light = |el: f64, az: f64| LightingParams {
        sun_elevation_deg: el,
        sun_azimuth_deg: az,
    };
    let mut cases: Vec<(&str, SceneSetup)> = vec![
        (
            "morning",
            SceneSetup {
                lighting: light(12.0, 80.0),
                ..base.clone()
            },
        ),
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
    ];
    let mut shadow = base.clone();
    shadow.options.patch_shadow = true;
    cases.push(("patch_shadow", shadow));
    let mut blob = base.clone();
    blob.options.hill_blob = true;
    blob.options.hill_blob_bearing_deg = 10.0;
    cases.push(("hill_blob", blob));
    let mut arm = base.clone();
    arm.options.arm_in_view = ArmInView::Always;
    cases.push(("arm", arm));

    for (name, scene) in &cases {
        let (frame, truth) = render_scene(scene, 0, 1);
        let path = format!("{dir}/{name}.ppm");
        let mut f = std::fs::File::create(&path)?;
        write!(f, "P6\n{} {}\n255\n", frame.width(), frame.height())?;
        f.write_all(frame.pixels())?;
        eprintln!(
            "{path}: parachute {} px at {:?}",
            truth.parachute_area_px, truth.parachute_centroid
        );
    }

    // The peer: writing a frame's bytes from a per-pixel hash, the least
    // any per-pixel renderer does. The ratio is what the load-independent
    // comparison reads (DESIGN: ratios, not absolute times).
    let peer_ms = {
        let n = 200u64;
        let start = Instant::now();
        let mut sum = 0u64;
        for i in 0..n {
            let mut px = vec![0u8; 640 * 480 * 3];
            for (k, p) in px.iter_mut().enumerate() {
                let mut z = (k as u64) ^ i.wrapping_mul(0x9E37_79B9_7F4A_7C15);
                z = (z ^ (z >> 31)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                *p = (z >> 56) as u8;
            }
            sum += std::hint::black_box(px)[7] as u64;
        }
        std::hint::black_box(sum);
        start.elapsed().as_secs_f64() * 1000.0 / n as f64
    };
    // Timing: a reused renderer, as the simulated camera uses it.
    for (name, scene) in &cases {
        let mut r = Renderer::new(&scene.camera, 1);
        let n = 200;
        let start = Instant::now();
        let mut sum = 0u64;
        for i in 0..n {
            let (frame, _) = r.render(scene, i);
            sum += frame.pixels()[0] as u64;
        }
        let ms = start.elapsed().as_secs_f64() * 1000.0 / n as f64;
        println!(
            "{{\"bench\":\"render_frame\",\"case\":\"{name}\",\"width\":{},\"height\":{},\"ms_per_frame\":{ms:.3},\"peer_hash_fill_ms\":{peer_ms:.3},\"ratio\":{:.2},\"check\":{sum}}}",
            scene.camera.width,
            scene.camera.height,
            ms / peer_ms
        );
    }
    Ok(())
}
