//! MJPEG benchmark: 640x480 simulated frames (the calibration bench's
//! parachute 15 m ahead, each with its detection and mask) published at
//! 15 fps and streamed over HTTP to one client for `SECONDS` (default 10),
//! once plain and once with the overlay. The process's CPU time (all
//! threads: encoder, server, the client itself) over wall time is the cost;
//! goal: at most 0.25 of one core. The peer is the `image` crate's JPEG
//! encoder on the same frames at the same quality, timed against ours
//! (`jpeg-encoder`) in the same run. One JSON line per case.
//!
//! `cargo run --release -p backend --example bench_mjpeg [-- SECONDS]`

use backend::camera::{feed, jpeg, PublishedView, Variant};
use backend::live::Live;
use backend::{app, AppState};
use http_body_util::BodyExt;
use rover::devices::CameraControlSupport;
use rover::geo::Point;
use rover::mission::MissionHooks;
use rover::sim::{render_scene, CameraParams, SceneSetup};
use rover::vision::{
    sample_patch, Calibration, CalibrationState, Detector, VisionConfig, VisionView,
};
use serde_json::json;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

const TOKEN: &str = "bench-token-000000";
const FPS: f64 = 15.0;
const FRAMES: u64 = 30;

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(path)
}

/// User plus system CPU time of the whole process, seconds (/proc's
/// clock ticks are USER_HZ = 100 on Linux).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command name, which is in parentheses.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    // utime and stime are fields 14 and 15; `rest` starts at field 3.
    (ticks(11) + ticks(12)) / 100.0
}

/// The calibration bench's frames with their detections.
fn frames() -> (Vec<VisionView>, VisionConfig) {
    let camera = CameraParams::default();
    let mut scene = SceneSetup {
        camera,
        heading: std::f64::consts::FRAC_PI_2,
        cansat: Some(Point::new(0.0, 15.0)),
        ..SceneSetup::default()
    };
    let mut cfg = VisionConfig {
        ignore_above_row: Some(95),
        keep_mask: true,
        ..VisionConfig::default()
    };
    let clean = SceneSetup {
        cansat: None,
        ..scene
    };
    cfg.reference = Some(sample_patch(&render_scene(&clean, 0, 1).0, &cfg));
    let mut det = Detector::new(cfg.clone()).expect("config");
    let views = (0..FRAMES)
        .map(|k| {
            // The rover turns a little, so the frames differ.
            scene.heading = std::f64::consts::FRAC_PI_2 + 0.01 * k as f64;
            let (frame, _) = render_scene(&scene, k, 7);
            let detection = det.detect(&frame).expect("detect");
            VisionView {
                stamp: k as f64 / 10.0,
                frame: Arc::new(frame),
                detection,
                patch: cfg.patch,
                max_patch_drift: cfg.max_patch_drift,
                has_reference: true,
                profile: None,
                revision: 0,
            }
        })
        .collect();
    (views, cfg)
}

/// Milliseconds per frame to encode `views` with `f`, best of 3 passes.
fn time_per_frame(views: &[VisionView], f: impl Fn(&VisionView) -> usize) -> (f64, f64) {
    let mut best = f64::INFINITY;
    let mut bytes = 0;
    for _ in 0..3 {
        let start = Instant::now();
        bytes = views.iter().map(&f).sum::<usize>();
        best = best.min(start.elapsed().as_secs_f64() * 1e3 / views.len() as f64);
    }
    (best, bytes as f64 / views.len() as f64)
}

fn peer_encode(v: &VisionView) -> usize {
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, jpeg::QUALITY)
        .encode(
            v.frame.pixels(),
            v.frame.width(),
            v.frame.height(),
            image::ExtendedColorType::Rgb8,
        )
        .expect("peer encodes");
    out.len()
}

/// Reads the stream for `secs`, counting parts; returns (parts, bytes).
async fn read_stream(addr: String, path: &str, secs: f64, counted: Arc<AtomicU64>) -> u64 {
    let tcp = tokio::net::TcpStream::connect(&addr)
        .await
        .expect("connect");
    let _ = tcp.set_nodelay(true);
    let (mut sender, conn) =
        hyper::client::conn::http1::handshake(hyper_util::rt::TokioIo::new(tcp))
            .await
            .expect("handshake");
    tokio::spawn(conn);
    let req = axum::http::Request::get(path)
        .header("host", &addr)
        .header("authorization", format!("Bearer {TOKEN}"))
        .body(http_body_util::Empty::<axum::body::Bytes>::new())
        .expect("request");
    let mut body = sender
        .send_request(req)
        .await
        .expect("response")
        .into_body();
    let marker = b"--comeback-frame\r\n";
    let mut bytes = 0u64;
    let end = tokio::time::Instant::now() + Duration::from_secs_f64(secs);
    while let Ok(Some(Ok(frame))) = tokio::time::timeout_at(end, body.frame()).await {
        if let Some(data) = frame.data_ref() {
            bytes += data.len() as u64;
            let parts = data.windows(marker.len()).filter(|w| w == marker).count();
            counted.fetch_add(parts as u64, Ordering::Relaxed);
        }
    }
    bytes
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let secs: f64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10.0);
    let (views, cfg) = frames();

    // Encoders head to head on the same frames.
    let (ours_ms, ours_bytes) = time_per_frame(&views, |v| {
        jpeg::encode_rgb(v.frame.pixels(), v.frame.width(), v.frame.height())
            .expect("encodes")
            .len()
    });
    let (peer_ms, peer_bytes) = time_per_frame(&views, peer_encode);
    let (overlay_ms, _) = time_per_frame(&views, |v| {
        let p = PublishedView {
            view: v.clone(),
            at: Instant::now(),
        };
        feed::encode(&p, Variant::Overlay)
            .expect("encodes")
            .jpeg
            .len()
    });

    let (live, mut ends) = Live::idle();
    ends.calibration(&CalibrationState {
        calibration: Calibration::of(&cfg),
        profile: None,
        frame_width: cfg.frame_width,
        frame_height: cfg.frame_height,
        camera_controls: CameraControlSupport::default(),
        revision: 0,
        last_outcome: None,
    });
    let runs = std::env::temp_dir().join(format!("comeback-bench-mjpeg-{}", std::process::id()));
    let state = AppState::new(TOKEN, live.clone(), runs.clone(), repo("maps"), None);
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr").to_string();
    tokio::spawn(async move {
        let _ = axum::serve(listener, app(state)).await;
    });

    // The camera: a thread publishing at 15 fps, as the loop would.
    let stop = Arc::new(AtomicBool::new(false));
    let publisher = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let start = Instant::now();
            let mut k = 0u64;
            while !stop.load(Ordering::Relaxed) {
                let due = Duration::from_secs_f64(k as f64 / FPS);
                if let Some(wait) = due.checked_sub(start.elapsed()) {
                    std::thread::sleep(wait);
                }
                ends.publish_frame(views[(k % FRAMES) as usize].clone());
                k += 1;
            }
        })
    };

    for (case, path) in [
        ("plain", "/api/camera/stream"),
        ("overlay", "/api/camera/stream?overlay=1"),
    ] {
        let counted = Arc::new(AtomicU64::new(0));
        let reader = tokio::spawn(read_stream(addr.clone(), path, secs + 1.0, counted.clone()));
        // One second to settle, then measure.
        tokio::time::sleep(Duration::from_secs(1)).await;
        let (cpu0, wall0, parts0) = (
            cpu_seconds(),
            Instant::now(),
            counted.load(Ordering::Relaxed),
        );
        tokio::time::sleep(Duration::from_secs_f64(secs)).await;
        let (cpu1, wall, parts1) = (
            cpu_seconds(),
            wall0.elapsed().as_secs_f64(),
            counted.load(Ordering::Relaxed),
        );
        let bytes = reader.await.unwrap_or(0);
        let share = (cpu1 - cpu0) / wall;
        let received = parts1 - parts0;
        let line = json!({
            "bench": "mjpeg",
            "case": case,
            "width": cfg.frame_width,
            "height": cfg.frame_height,
            "fps_published": FPS,
            "seconds": wall,
            "frames_received": received,
            "fps_received": received as f64 / wall,
            "stream_bytes": bytes,
            "cpu_share_of_one_core": share,
            "goal": 0.25,
            "ok": share <= 0.25,
            "encoder": "jpeg-encoder 0.7",
            "encode_ms_per_frame": if case == "plain" { ours_ms } else { overlay_ms },
            "jpeg_bytes_per_frame": ours_bytes,
            "peer": "image 0.25 JpegEncoder (plain frame)",
            "peer_encode_ms_per_frame": peer_ms,
            "peer_jpeg_bytes_per_frame": peer_bytes,
            "ratio_to_peer": ours_ms / peer_ms,
        });
        println!("{line}");
    }
    stop.store(true, Ordering::Relaxed);
    let _ = publisher.join();
    let _ = std::fs::remove_dir_all(&runs);
}
