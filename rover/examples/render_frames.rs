//! Renders the simulated camera's view of a landed parachute under a few
//! lighting conditions and failure options, writes them as PPM files into a
//! directory (default `frames/`) for eyeballing. (Render timing:
//! `examples/bench_render.rs`.)
//!
//! `cargo run --release -p rover --example render_frames -- [dir]`

use rover::sim::{render_scene, ArmInView, LightingParams, SceneSetup};
use std::io::Write;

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

    Ok(())
}
