//! The frames and calibration APIs against a live simulated mission: the
//! calibration bench (`scenarios/calibration.toml`, the parachute 15 m
//! ahead) with `configs/blob.toml`, held still by `wait_for_start`, paced
//! in real time (or a few times faster) while the tests look through the
//! camera. Requests go through `app(state)` with tower's `oneshot`, streams
//! over a loopback socket.

use crate::common::{call, repo, scratch};

use axum::body::{Body, Bytes};
use axum::http::{header, HeaderMap, Request, StatusCode};
use axum::Router;
use backend::live::{self, Live};
use backend::{app, AppState};
use http_body_util::BodyExt;
use rover::controller::config::RoverConfig;
use rover::mission::{MissionCommand, RunOptions};
use rover::sim::Scenario;
use rover::stepper::Stepper;
use serde_json::{json, Value};
use std::path::PathBuf;
use std::time::{Duration, Instant};

const TOKEN: &str = "camera-test-token-0123";

/// A served calibration-bench mission; aborted when dropped.
struct Bench {
    live: Live,
    router: Router,
    runs: PathBuf,
    profiles: PathBuf,
    handle: Option<std::thread::JoinHandle<()>>,
    /// The stepped clock, when the bench runs on one.
    stepper: Option<Stepper>,
}

impl Drop for Bench {
    fn drop(&mut self) {
        self.live.command(MissionCommand::Abort);
        if let Some(stepper) = &self.stepper {
            stepper.release();
        }
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

async fn bench(label: &str, pace: f64, change: impl FnOnce(&mut Scenario)) -> Bench {
    bench_on(label, Some(pace), None, change).await
}

/// The bench on a stepped clock: it runs a tick only when the test grants one.
async fn stepped_bench(label: &str) -> (Bench, Stepper) {
    let stepper = Stepper::new();
    let b = bench_on(label, None, Some(stepper.clone()), |_| {}).await;
    (b, stepper)
}

async fn bench_on(
    label: &str,
    pace: Option<f64>,
    stepper: Option<Stepper>,
    change: impl FnOnce(&mut Scenario),
) -> Bench {
    let mut scenario = Scenario::load(&repo("scenarios/calibration.toml")).expect("scenario");
    change(&mut scenario);
    let config = RoverConfig::load(&repo("configs/blob.toml")).expect("config");
    let dir = scratch("camera", label);
    let runs = dir.join("runs");
    let profiles = dir.join("calibration");
    let opts = RunOptions {
        runs_dir: runs.clone(),
        pace,
        wait_for_start: true,
        stepper: stepper.clone(),
        ..RunOptions::default()
    };
    let (live, handle) = live::spawn_sim(scenario, config, opts).expect("mission thread");
    let state = AppState::new(TOKEN, live.clone(), runs.clone(), repo("maps"), None)
        .with_calibration_dir(profiles.clone());
    let router = app(state);
    let mut rx = live.calibration.clone();
    tokio::time::timeout(Duration::from_secs(30), rx.wait_for(Option::is_some))
        .await
        .expect("the blobfinder's calibration is published")
        .expect("open");
    Bench {
        live,
        router,
        runs,
        profiles,
        handle: Some(handle),
        stepper,
    }
}

fn req(method: &str, path: &str, body: Option<String>) -> Request<Body> {
    Request::builder()
        .method(method)
        .uri(path)
        .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
        .header(header::CONTENT_TYPE, "application/json")
        .body(body.map_or_else(Body::empty, Body::from))
        .expect("request")
}

fn json_of(body: &[u8]) -> Value {
    serde_json::from_slice(body)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(body)))
}

async fn get_json(router: &Router, path: &str) -> Value {
    let (s, _, body) = call(router, req("GET", path, None)).await;
    assert_eq!(
        s,
        StatusCode::OK,
        "{path}: {}",
        String::from_utf8_lossy(&body)
    );
    json_of(&body)
}

async fn put_calibration(router: &Router, cal: &Value) -> (StatusCode, Value) {
    let (s, _, body) = call(
        router,
        req("PUT", "/api/calibration", Some(cal.to_string())),
    )
    .await;
    (s, json_of(&body))
}

/// The first detection processed with calibration `revision` or later.
async fn detection_at(router: &Router, revision: u64) -> Value {
    let end = Instant::now() + Duration::from_secs(20);
    loop {
        let d = get_json(router, "/api/camera/detection").await;
        if d["revision"].as_u64().expect("revision") >= revision {
            return d;
        }
        assert!(
            Instant::now() < end,
            "timed out waiting for a frame with revision {revision}: {d}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// Polls telemetry until `pred` holds (or fails after 30 s of wall time).
async fn telemetry_until(live: &Live, what: &str, pred: impl Fn(&Value) -> bool) -> Value {
    let end = Instant::now() + Duration::from_secs(30);
    loop {
        let t = serde_json::to_value(&*live.telemetry.borrow().clone()).expect("json");
        if pred(&t) {
            return t;
        }
        assert!(Instant::now() < end, "timed out waiting for {what}: {t}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_calibrations_are_refused_by_field_and_change_nothing() {
    let b = bench("validation", 2.0, |_| {}).await;
    let before = get_json(&b.router, "/api/calibration").await;
    assert_eq!(before["frame"], json!({"width": 640, "height": 480}));
    assert_eq!(
        before["camera_controls"],
        json!({"gain": false, "exposure": false, "white_balance_lock": false})
    );
    assert_eq!(before["revision"], 0);
    assert_eq!(before["profile"], Value::Null);
    let good = before["calibration"].clone();
    // blob.toml's vision: the horizon row and wider margins; the sim's
    // pre-run calibration gave the reference.
    assert_eq!(good["vision"]["ignore_above_row"], 95);
    assert_eq!(good["vision"]["margin_r"]["min_half_width"], 0.06);
    assert!(
        good["vision"]["reference"]["mean_r"]
            .as_f64()
            .expect("reference")
            > 0.4
    );

    let (s, _, body) = call(
        &b.router,
        req("PUT", "/api/calibration", Some("{\"vision\":".into())),
    )
    .await;
    assert_eq!(s, StatusCode::BAD_REQUEST);
    assert_eq!(json_of(&body)["error"]["code"], "bad_request");
    let mut unknown = good.clone();
    unknown["vision"]["wobble"] = json!(1);
    let (s, e) = put_calibration(&b.router, &unknown).await;
    assert_eq!(s, StatusCode::BAD_REQUEST, "{e}");
    assert_eq!(e["error"]["field"], "vision.wobble");

    type Change = Box<dyn Fn(&mut Value)>;
    let cases: Vec<(&str, Change)> = vec![
        (
            "vision.min_area",
            Box::new(|c| c["vision"]["min_area"] = json!(0)),
        ),
        (
            "vision.min_area",
            Box::new(|c| c["vision"]["max_area"] = json!(10)),
        ),
        (
            "vision.patch",
            Box::new(|c| {
                c["vision"]["patch"] = json!({"x": 630, "y": 400, "width": 60, "height": 60})
            }),
        ),
        (
            "vision.margin_r.sigmas",
            Box::new(|c| c["vision"]["margin_r"]["sigmas"] = json!(-1.0)),
        ),
        (
            "vision.ignore_above_row",
            Box::new(|c| c["vision"]["ignore_above_row"] = json!(480)),
        ),
        (
            "camera.gain",
            Box::new(|c| c["camera"]["gain"] = json!(2.0)),
        ),
        // A control this camera does not have.
        (
            "camera.gain",
            Box::new(|c| c["camera"]["gain"] = json!(0.5)),
        ),
    ];
    for (field, change) in cases {
        let mut c = good.clone();
        change(&mut c);
        let (s, e) = put_calibration(&b.router, &c).await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{field}: {e}");
        assert_eq!(e["error"]["code"], "invalid");
        assert_eq!(e["error"]["field"], field, "{e}");
    }
    assert_eq!(get_json(&b.router, "/api/calibration").await, before);
    // The same through a profile: saved files are checked too.
    let mut off = good.clone();
    off["vision"]["min_area"] = json!(0);
    let (s, _, body) = call(
        &b.router,
        req(
            "PUT",
            "/api/calibration/profiles/bad",
            Some(off.to_string()),
        ),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(json_of(&body)["error"]["field"], "vision.min_area");
    assert!(!b.profiles.join("bad.toml").exists());
    let (s, _, _) = call(&b.router, req("PUT", "/api/calibration/profiles/a.b", None)).await;
    assert_eq!(s, StatusCode::BAD_REQUEST);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_calibration_changes_detection_from_the_next_frame_and_profiles_persist() {
    let b = bench("activation", 2.0, |_| {}).await;
    let cal = get_json(&b.router, "/api/calibration").await["calibration"].clone();
    let d = detection_at(&b.router, 0).await;
    let blobs = d["blobs"].as_array().expect("blobs");
    assert!(!blobs.is_empty(), "the parachute 15 m ahead: {d}");
    let area = blobs[0]["area"].as_u64().expect("area");
    assert!(area > 200, "{d}");
    assert!(d["mask_pixels"].as_u64().expect("mask") >= area);

    // Larger than the parachute: no blob from the next frame on.
    let mut tight = cal.clone();
    tight["vision"]["min_area"] = json!(area * 10);
    let (s, applied) = put_calibration(&b.router, &tight).await;
    assert_eq!(s, StatusCode::OK, "{applied}");
    assert_eq!(applied["revision"], 1);
    assert_eq!(applied["calibration"], tight);
    let d = detection_at(&b.router, 1).await;
    assert_eq!(d["blobs"], json!([]), "{d}");
    telemetry_until(&b.live, "no blob in telemetry", |t| {
        t["vision"]["blobs"] == 0 && t["vision"]["frame_index"].as_u64().is_some()
    })
    .await;

    // Saved as a profile (the active settings: empty body), listed, refused
    // a second time unless overwriting.
    let save = |q: &str| req("PUT", &format!("/api/calibration/profiles/tight{q}"), None);
    let (s, _, body) = call(&b.router, save("")).await;
    assert_eq!(s, StatusCode::CREATED, "{}", String::from_utf8_lossy(&body));
    let text = std::fs::read_to_string(b.profiles.join("tight.toml")).expect("profile file");
    assert!(
        text.contains(&format!("min_area = {}", area * 10)),
        "{text}"
    );
    let (s, _, _) = call(&b.router, save("")).await;
    assert_eq!(s, StatusCode::CONFLICT);
    let (s, _, _) = call(&b.router, save("?overwrite=true")).await;
    assert_eq!(s, StatusCode::OK);

    // Back to the start: the parachute again.
    let (s, applied) = put_calibration(&b.router, &cal).await;
    assert_eq!((s, applied["revision"].clone()), (StatusCode::OK, json!(2)));
    let d = detection_at(&b.router, 2).await;
    assert!(!d["blobs"].as_array().expect("blobs").is_empty(), "{d}");

    // Activating the profile applies it at once.
    let (s, _, body) = call(
        &b.router,
        req("POST", "/api/calibration/profiles/tight/activate", None),
    )
    .await;
    assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&body));
    let applied = json_of(&body);
    assert_eq!(applied["profile"], "tight");
    assert_eq!(applied["revision"], 3);
    let d = detection_at(&b.router, 3).await;
    assert_eq!(d["blobs"], json!([]));
    assert_eq!(d["profile"], "tight");
    let list = get_json(&b.router, "/api/calibration/profiles").await;
    assert_eq!(list["active"], "tight");
    assert_eq!(list["profiles"][0]["name"], "tight");
    assert_eq!(list["profiles"][0]["valid"], true);
    telemetry_until(&b.live, "telemetry names the profile", |t| {
        t["vision"]["profile"] == "tight"
    })
    .await;

    // A hand-edited profile that does not fit this camera is refused and
    // nothing changes; an unknown one is 404.
    let mut off = cal.clone();
    off["vision"]["patch"]["x"] = json!(600);
    let off: rover::vision::Calibration = serde_json::from_value(off).expect("calibration");
    std::fs::write(b.profiles.join("offframe.toml"), off.to_toml()).expect("write");
    let (s, _, body) = call(
        &b.router,
        req("POST", "/api/calibration/profiles/offframe/activate", None),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(json_of(&body)["error"]["field"], "vision.patch");
    let (s, _, _) = call(
        &b.router,
        req("POST", "/api/calibration/profiles/dusk/activate", None),
    )
    .await;
    assert_eq!(s, StatusCode::NOT_FOUND);
    assert_eq!(get_json(&b.router, "/api/calibration").await["revision"], 3);

    // A new server on the same folder, no mission: the profile is there.
    let (idle, _ends) = Live::idle();
    let other = app(
        AppState::new(TOKEN, idle, b.runs.clone(), repo("maps"), None)
            .with_calibration_dir(b.profiles.clone()),
    );
    let list = get_json(&other, "/api/calibration/profiles").await;
    let names: Vec<&str> = list["profiles"]
        .as_array()
        .expect("profiles")
        .iter()
        .map(|p| p["name"].as_str().expect("name"))
        .collect();
    assert_eq!(names, ["offframe", "tight"]);
    let p = get_json(&other, "/api/calibration/profiles/tight").await;
    assert_eq!(p["calibration"], tight);
    let (s, _, _) = call(&other, req("GET", "/api/calibration", None)).await;
    assert_eq!(s, StatusCode::CONFLICT, "no mission, nothing active");
}

/// An HTTP/1 client on a loopback socket.
async fn http_get(addr: &str, path: &str) -> hyper::Response<hyper::body::Incoming> {
    let tcp = tokio::net::TcpStream::connect(addr).await.expect("connect");
    let (mut sender, conn) =
        hyper::client::conn::http1::handshake(hyper_util::rt::TokioIo::new(tcp))
            .await
            .expect("handshake");
    tokio::spawn(conn);
    let req = Request::get(path)
        .header(header::HOST, addr)
        .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
        .body(http_body_util::Empty::<Bytes>::new())
        .expect("request");
    sender.send_request(req).await.expect("response")
}

/// A part's headers (names in lower case) and its JPEG.
type Part = (Vec<(String, String)>, Vec<u8>);

/// Reads an MJPEG body part by part.
struct Parts {
    body: hyper::body::Incoming,
    buf: Vec<u8>,
    boundary: String,
}

impl Parts {
    async fn next(&mut self) -> Part {
        loop {
            if let Some((part, used)) = self.parse() {
                self.buf.drain(..used);
                return part;
            }
            let frame = tokio::time::timeout(Duration::from_secs(20), self.body.frame())
                .await
                .expect("a part in time")
                .expect("open")
                .expect("ok");
            if let Some(data) = frame.data_ref() {
                self.buf.extend_from_slice(data);
            }
        }
    }

    /// A whole part at the front of the buffer, and the bytes it took.
    fn parse(&self) -> Option<(Part, usize)> {
        let start = format!("--{}\r\n", self.boundary);
        assert!(
            self.buf.len() < start.len() || self.buf.starts_with(start.as_bytes()),
            "a part starts with the boundary"
        );
        let head_end = self.buf.windows(4).position(|w| w == b"\r\n\r\n")?;
        let head = std::str::from_utf8(&self.buf[start.len()..head_end]).expect("ascii headers");
        let headers: Vec<(String, String)> = head
            .split("\r\n")
            .map(|l| {
                let (k, v) = l.split_once(": ").expect("header line");
                (k.to_ascii_lowercase(), v.to_string())
            })
            .collect();
        let len: usize = headers
            .iter()
            .find(|(k, _)| k == "content-length")
            .expect("Content-Length")
            .1
            .parse()
            .expect("a length");
        let body_start = head_end + 4;
        if self.buf.len() < body_start + len + 2 {
            return None;
        }
        assert_eq!(&self.buf[body_start + len..body_start + len + 2], b"\r\n");
        let jpeg = self.buf[body_start..body_start + len].to_vec();
        Some(((headers, jpeg), body_start + len + 2))
    }
}

async fn serve(router: Router) -> String {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr").to_string();
    tokio::spawn(async move {
        let _ = axum::serve(listener, router).await;
    });
    addr
}

async fn open_parts(addr: &str, path: &str) -> (HeaderMap, Parts) {
    let resp = http_get(addr, path).await;
    assert_eq!(resp.status(), StatusCode::OK);
    let headers = resp.headers().clone();
    let ct = headers[header::CONTENT_TYPE]
        .to_str()
        .expect("ascii")
        .to_string();
    let boundary = ct
        .strip_prefix("multipart/x-mixed-replace; boundary=")
        .unwrap_or_else(|| panic!("content type {ct}"))
        .to_string();
    (
        headers,
        Parts {
            body: resp.into_body(),
            buf: Vec::new(),
            boundary,
        },
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_mjpeg_stream_and_single_frames_decode() {
    let b = bench("mjpeg", 2.0, |_| {}).await;
    let addr = serve(b.router.clone()).await;
    let (headers, mut parts) = open_parts(&addr, "/api/camera/stream?overlay=1").await;
    assert_eq!(headers[header::CACHE_CONTROL], "no-store");
    let mut last_index = None;
    for _ in 0..3 {
        let (h, jpeg) = parts.next().await;
        let get = |k: &str| h.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
        assert_eq!(get("content-type").as_deref(), Some("image/jpeg"));
        let index: u64 = get("x-frame-index").expect("index").parse().expect("n");
        assert!(last_index.is_none_or(|l| index > l), "newer frames only");
        last_index = Some(index);
        let img = image::load_from_memory_with_format(&jpeg, image::ImageFormat::Jpeg)
            .expect("a JPEG that decodes");
        assert_eq!((img.width(), img.height()), (640, 480));
        // The overlay: the patch outlined in white (the fabric is orange).
        let rgb = img.to_rgb8();
        let p = rgb.get_pixel(560, 430).0;
        assert!(p.iter().all(|&c| c > 180), "patch outline {p:?}");
    }
    assert_eq!(b.live.frame_demand.streams(), 1);
    drop(parts);

    // One frame, plain and as a mask.
    let (s, h, body) = call(&b.router, req("GET", "/api/camera/frame.jpg", None)).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(h[header::CONTENT_TYPE], "image/jpeg");
    assert!(h.contains_key("x-frame-index") && h.contains_key("x-frame-time"));
    let img = image::load_from_memory_with_format(&body, image::ImageFormat::Jpeg).expect("jpeg");
    assert_eq!((img.width(), img.height()), (640, 480));
    let d = get_json(&b.router, "/api/camera/detection").await;
    let (s, _, body) = call(
        &b.router,
        req("GET", "/api/camera/frame.jpg?view=mask", None),
    )
    .await;
    assert_eq!(s, StatusCode::OK);
    let mask = image::load_from_memory_with_format(&body, image::ImageFormat::Jpeg)
        .expect("jpeg")
        .to_luma8();
    let white = mask.pixels().filter(|p| p.0[0] > 128).count() as f64;
    let expected = d["mask_pixels"].as_f64().expect("mask pixels");
    assert!(
        (white - expected).abs() < 0.2 * expected + 300.0,
        "{white} white pixels, the detector's mask has {expected}"
    );

    for (path, status, field) in [
        (
            "/api/camera/stream?fps=30",
            StatusCode::UNPROCESSABLE_ENTITY,
            "fps",
        ),
        (
            "/api/camera/frame.jpg?view=thermal",
            StatusCode::BAD_REQUEST,
            "view",
        ),
        (
            "/api/camera/frame.jpg?size=big",
            StatusCode::BAD_REQUEST,
            "size",
        ),
    ] {
        let (s, _, body) = call(&b.router, req("GET", path, None)).await;
        assert_eq!(s, status, "{path}");
        assert_eq!(json_of(&body)["error"]["field"], field, "{path}");
    }
    let anonymous = Request::get("/api/camera/frame.jpg")
        .body(Body::empty())
        .expect("req");
    assert_eq!(call(&b.router, anonymous).await.0, StatusCode::UNAUTHORIZED);
}

/// Runs `n` more ticks and returns how many the loop has finished (the wait
/// blocks, so it runs off the async workers; it fails only if the loop stops
/// ticking).
async fn step(stepper: &Stepper, n: u64) -> u64 {
    let s = stepper.clone();
    tokio::task::spawn_blocking(move || s.step(n, Duration::from_secs(60)))
        .await
        .expect("join")
        .unwrap_or_else(|e| panic!("{e}"))
}

/// The loop never waits on a stream client: on a stepped clock, every tick
/// granted runs while two clients that never read hold their streams open,
/// and a client that reads meanwhile still gets newer and newer frames.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stalled_stream_client_never_holds_up_the_loop() {
    use std::sync::atomic::{AtomicU64, Ordering};
    use tokio::io::AsyncWriteExt;
    let (b, stepper) = stepped_bench("stalled").await;
    let addr = serve(b.router.clone()).await;
    // Two clients that ask for streams and never read a byte.
    let mut stalled = Vec::new();
    for path in ["/api/camera/stream", "/api/camera/stream?overlay=1"] {
        let mut tcp = tokio::net::TcpStream::connect(&addr)
            .await
            .expect("connect");
        let request =
            format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nAuthorization: Bearer {TOKEN}\r\n\r\n");
        tcp.write_all(request.as_bytes()).await.expect("write");
        stalled.push(tcp);
    }
    let end = Instant::now() + Duration::from_secs(30);
    while b.live.frame_demand.streams() < 2 {
        assert!(
            Instant::now() < end,
            "timed out waiting for the stalled streams to open"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    // A client that reads meanwhile, counting its parts and keeping the
    // newest frame index (plus one).
    let (_, mut parts) = open_parts(&addr, "/api/camera/stream?view=mask").await;
    let seen = std::sync::Arc::new(AtomicU64::new(0));
    let newest = std::sync::Arc::new(AtomicU64::new(0));
    let reader = {
        let (seen, newest) = (seen.clone(), newest.clone());
        tokio::spawn(async move {
            loop {
                let (h, _) = parts.next().await;
                let index: u64 = h
                    .iter()
                    .find(|(n, _)| n == "x-frame-index")
                    .and_then(|(_, v)| v.parse().ok())
                    .expect("index");
                // Stored as index + 1: 0 means none yet.
                assert!(
                    index + 1 > newest.load(Ordering::SeqCst),
                    "newer frames only"
                );
                newest.store(index + 1, Ordering::SeqCst);
                seen.fetch_add(1, Ordering::SeqCst);
            }
        })
    };
    // Tick by tick until the reader has 40 parts: every step must complete.
    let mut ticks = step(&stepper, 1).await;
    let end = Instant::now() + Duration::from_secs(60);
    while seen.load(Ordering::SeqCst) < 40 {
        assert!(
            Instant::now() < end,
            "timed out waiting for 40 parts at the reading client ({} after {ticks} ticks)",
            seen.load(Ordering::SeqCst)
        );
        ticks = step(&stepper, 1).await;
        // Keeps the mission from racing ahead of the 15 fps stream.
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    reader.abort();
    // And with only the stalled clients left, 200 more ticks all run.
    let granted = ticks + 200;
    assert_eq!(step(&stepper, 200).await, granted);
    assert!(
        b.live.frame_demand.streams() >= 2,
        "the stalled streams are still open"
    );
    let t = b.live.telemetry.borrow().t;
    assert!(
        (t - (granted - 1) as f64 * 0.1).abs() < 1e-6,
        "the mission clock is at the last tick granted: {t}"
    );
    assert!(
        b.live
            .frames
            .borrow()
            .as_ref()
            .is_some_and(|f| f.view.stamp > 0.0),
        "frames were captured while the stalled clients watched"
    );
    drop(stalled);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_shaded_patch_falls_back_to_the_reference_and_telemetry_and_log_say_so() {
    let b = bench("shaded", 2.0, |s| s.camera_options.patch_shadow = true).await;
    b.live.frame_demand.lease(Duration::from_secs(60));
    let t = telemetry_until(&b.live, "fallback in telemetry", |t| {
        t["vision"]["fallback"] == true
    })
    .await;
    let v = &t["vision"];
    assert!(
        v["drift"].as_f64().expect("drift") > v["max_drift"].as_f64().expect("bound"),
        "{v}"
    );
    assert!(
        v["thresholds"].is_object(),
        "thresholds from the reference: {v}"
    );
    // Detection goes on with the reference: the parachute is still found.
    let d = get_json(&b.router, "/api/camera/detection").await;
    assert_eq!(d["fallback"], true);
    assert!(!d["blobs"].as_array().expect("blobs").is_empty(), "{d}");
    // Said once in the run log, as a warning of the vision component.
    let run_id = b.live.run.borrow().id.clone().expect("run id");
    let log_path = b.runs.join(&run_id).join("log.jsonl");
    let end = Instant::now() + Duration::from_secs(20);
    let rejected = loop {
        let text = std::fs::read_to_string(&log_path).unwrap_or_default();
        let records: Vec<Value> = text
            .lines()
            .filter_map(|l| serde_json::from_str(l).ok())
            .filter(|r: &Value| r["component"] == "vision" && r["level"] == "warn")
            .collect();
        if !records.is_empty() {
            break records;
        }
        assert!(
            Instant::now() < end,
            "timed out waiting for a fallback record in {}",
            log_path.display()
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    assert_eq!(rejected.len(), 1, "logged when it starts, not every frame");
    assert_eq!(
        rejected[0]["msg"],
        "sample patch rejected: thresholds from the reference"
    );
    // Re-calibrating on the shaded patch makes it the reference: no fallback.
    let (s, _, body) = call(&b.router, req("POST", "/api/calibration/sample", None)).await;
    assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&body));
    let sampled = json_of(&body);
    let reference = &sampled["calibration"]["vision"]["reference"];
    assert!(
        (reference["mean_r"].as_f64().expect("r") - d["patch"]["mean_r"].as_f64().expect("r"))
            .abs()
            < 0.02,
        "{reference} vs {}",
        d["patch"]
    );
    let revision = sampled["revision"].as_u64().expect("revision");
    let d = detection_at(&b.router, revision).await;
    assert_eq!(d["fallback"], false, "{d}");
    telemetry_until(&b.live, "fallback over", |t| {
        t["vision"]["fallback"] == false
    })
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_camera_that_disappears_fails_the_blobfinder_until_it_returns() {
    let b = bench("unplugged", 4.0, |s| {
        s.faults.push(rover::sim::Fault {
            device: rover::sim::FaultDevice::Camera,
            at_s: 4.0,
            duration_s: Some(40.0),
            kind: rover::sim::FaultKind::Error,
            value_deg: None,
        })
    })
    .await;
    let _watching = b.live.frame_demand.stream();
    // Telemetry published before the first tick lists no devices yet, so a
    // missing blobfinder means "not yet", not a failure.
    let blobfinder = |t: &Value| {
        t["devices"]
            .as_array()
            .and_then(|devices| devices.iter().find(|d| d["kind"] == "blobfinder"))
            .cloned()
            .unwrap_or(Value::Null)
    };
    let t = telemetry_until(&b.live, "the blobfinder failed", |t| {
        blobfinder(t)["status"] == "failed"
    })
    .await;
    assert!(
        blobfinder(&t)["error"]
            .as_str()
            .expect("error")
            .contains("simulated fault"),
        "{}",
        blobfinder(&t)
    );
    // Past the last good frame's freshness: the frames API says why.
    tokio::time::sleep(Duration::from_millis(1200)).await;
    let (s, _, body) = call(&b.router, req("GET", "/api/camera/frame.jpg", None)).await;
    assert_eq!(s, StatusCode::SERVICE_UNAVAILABLE);
    let e = json_of(&body);
    assert!(
        e["error"]["message"]
            .as_str()
            .expect("message")
            .contains("has failed"),
        "{e}"
    );
    // Plugged back in: healthy again, and frames flow.
    telemetry_until(&b.live, "the blobfinder back", |t| {
        blobfinder(t)["status"] == "ok"
    })
    .await;
    let (s, _, _) = call(&b.router, req("GET", "/api/camera/frame.jpg", None)).await;
    assert_eq!(s, StatusCode::OK);
}
