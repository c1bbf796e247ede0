//! Recorded camera frames over HTTP, `GET /api/runs/{id}/frame.jpg?t=`:
//! the frame at or just before mission time t, from records written by the
//! rover's own record sink (frames 16, 24 and 32 pixels wide at mission
//! seconds 1, 2 and 3, so the width says which frame came back); a bad t,
//! a time before the first frame and a run without frames; and records cut
//! short (no summary section, a chunk cut in half, junk after the magic).

use crate::common::{call, repo, scratch};

use axum::body::Body;
use axum::http::{header, Request, StatusCode};
use backend::live::Live;
use backend::{app, AppState};
use rover::controller::config::RoverConfig;
use rover::devices::Frame;
use rover::record::sink::McapSink;
use rover::record::{MissionRecord, RecordMsg, RecordOptions};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::Arc;

const TOKEN: &str = "frames-test-token-0123";
const START: u64 = 1_750_000_000_000_000_000;
const WIDTHS: [u32; 3] = [16, 24, 32];

fn mission() -> MissionRecord {
    MissionRecord {
        run_id: "frames".into(),
        label: "frames".into(),
        seed: 1,
        config_name: "all".into(),
        kind: "sim".into(),
        zone: rover::geo::UtmZone {
            number: 11,
            letter: 'S',
        },
        flag: None,
        ground_alt_m: 0.0,
        map_name: None,
        devices: Vec::new(),
        tick_hz: 10.0,
        time_limit_s: None,
        start_bearing_deg: None,
        start_unix_ns: START,
    }
}

/// Run `id` in `runs`: its log and a finished record holding `frames`
/// frames (`WIDTHS`, at mission seconds 1, 2, 3), one chunk each.
fn record_run(runs: &Path, id: &str, frames: usize) -> PathBuf {
    let dir = runs.join(id);
    std::fs::create_dir_all(&dir).expect("run dir");
    std::fs::write(dir.join("log.jsonl"), "{\"t\":0,\"msg\":\"run starts\"}\n").expect("log");
    let path = dir.join("run.mcap");
    let options = RecordOptions {
        frame_rate_hz: 10.0,
        ..RecordOptions::default()
    };
    let mut sink = McapSink::create(&path, START, options).expect("sink");
    let config = RoverConfig::load(&repo("configs/all.toml")).expect("config");
    sink.handle(RecordMsg::Start {
        mission: Box::new(mission()),
        config: Box::new(config),
        map_json: None,
    });
    sink.flush();
    for (i, w) in WIDTHS.into_iter().take(frames).enumerate() {
        // Each frame its own shade too, so no two encode alike.
        let pixels = vec![60 + 50 * i as u8; (w * 8 * 3) as usize];
        let frame = Frame::from_rgb(w, 8, pixels, i as u64).expect("frame");
        sink.handle(RecordMsg::Frame {
            t: (i + 1) as f64,
            frame: Arc::new(frame),
        });
        sink.flush();
    }
    assert_eq!(sink.finish(), None, "written without error");
    path
}

/// The MCAP magic, at both ends of a finished file.
const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// Where a finished MCAP file's summary section starts: the first field of
/// its footer (opcode, length, then summary start; the end magic after).
fn summary_start(file: &[u8]) -> usize {
    assert!(file.ends_with(MAGIC), "a finished file");
    let footer = file.len() - MAGIC.len() - (1 + 8 + 20);
    assert_eq!(file[footer], 0x02, "the footer record");
    let at = u64::from_le_bytes(file[footer + 9..footer + 17].try_into().expect("8 bytes"));
    let at = usize::try_from(at).expect("offset");
    assert!(at > MAGIC.len() && at < footer, "a summary section");
    at
}

fn router(runs: PathBuf) -> axum::Router {
    let (live, _ends) = Live::idle();
    app(AppState::new(TOKEN, live, runs, repo("maps"), None))
}

fn get(path: &str) -> Request<Body> {
    Request::get(path)
        .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
        .body(Body::empty())
        .expect("request")
}

fn error(body: &[u8]) -> Value {
    let v: Value = serde_json::from_slice(body)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(body)));
    v["error"].clone()
}

/// The width of the JPEG in `body`.
fn width(body: &[u8]) -> u32 {
    assert!(body.starts_with(&[0xFF, 0xD8]), "a JPEG");
    image::load_from_memory(body).expect("decodes").width()
}

#[tokio::test]
async fn the_frame_at_or_just_before_t_is_served_with_cache_headers() {
    let runs = scratch("run_frames", "pick");
    record_run(&runs, "r1", 3);
    let router = router(runs.clone());
    for (t, want_width, want_t) in [
        ("2.5", 24, "2"),
        ("2", 24, "2"),
        ("1.999", 16, "1"),
        ("1", 16, "1"),
        ("3.7", 32, "3"),
        ("1e3", 32, "3"),
    ] {
        let (s, h, body) = call(&router, get(&format!("/api/runs/r1/frame.jpg?t={t}"))).await;
        assert_eq!(
            s,
            StatusCode::OK,
            "t={t}: {}",
            String::from_utf8_lossy(&body)
        );
        assert_eq!(h[header::CONTENT_TYPE], "image/jpeg");
        assert_eq!(width(&body), want_width, "t={t}");
        assert_eq!(h["x-frame-t"], want_t, "t={t}");
        assert!(
            h[header::CACHE_CONTROL]
                .to_str()
                .expect("ascii")
                .contains("immutable"),
            "a finished record's frame never changes: {:?}",
            h[header::CACHE_CONTROL]
        );
    }
    // The ETag names the frame: a client holding it gets 304, no body.
    let (_, h, _) = call(&router, get("/api/runs/r1/frame.jpg?t=2.5")).await;
    let etag = h[header::ETAG].to_str().expect("etag").to_string();
    let (_, h2, _) = call(&router, get("/api/runs/r1/frame.jpg?t=2.9")).await;
    assert_eq!(h2[header::ETAG], etag.as_str(), "same frame, same tag");
    let req = Request::get("/api/runs/r1/frame.jpg?t=2.2")
        .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
        .header(header::IF_NONE_MATCH, &etag)
        .body(Body::empty())
        .expect("request");
    let (s, _, body) = call(&router, req).await;
    assert_eq!(s, StatusCode::NOT_MODIFIED);
    assert!(body.is_empty());
    let (_, h3, _) = call(&router, get("/api/runs/r1/frame.jpg?t=3")).await;
    assert_ne!(
        h3[header::ETAG],
        etag.as_str(),
        "another frame, another tag"
    );
    // The token is needed, as for every run read.
    let (s, _, _) = call(
        &router,
        Request::get("/api/runs/r1/frame.jpg?t=2")
            .body(Body::empty())
            .expect("request"),
    )
    .await;
    assert_eq!(s, StatusCode::UNAUTHORIZED);
    let _ = std::fs::remove_dir_all(&runs);
}

#[tokio::test]
async fn no_frame_is_404_and_a_bad_t_is_400_with_the_json_error() {
    let runs = scratch("run_frames", "errors");
    record_run(&runs, "r1", 3);
    record_run(&runs, "blind", 0);
    std::fs::create_dir_all(runs.join("old")).expect("dir");
    std::fs::write(runs.join("old/log.jsonl"), "{\"t\":0}\n").expect("log");
    let router = router(runs.clone());
    for (path, what) in [
        ("/api/runs/r1/frame.jpg?t=0.5", "before the first frame"),
        ("/api/runs/r1/frame.jpg?t=0", "at 0, before the first frame"),
        ("/api/runs/blind/frame.jpg?t=2", "a record without frames"),
        ("/api/runs/old/frame.jpg?t=2", "a run without a record"),
        ("/api/runs/nope/frame.jpg?t=2", "no such run"),
    ] {
        let (s, _, body) = call(&router, get(path)).await;
        assert_eq!(
            s,
            StatusCode::NOT_FOUND,
            "{what}: {}",
            String::from_utf8_lossy(&body)
        );
        let e = error(&body);
        assert_eq!(e["code"], "not_found", "{what}: {e}");
        assert!(e["message"].is_string(), "{what}: {e}");
    }
    // The frames' extent, which the console reads first.
    for (id, count, first, last) in [
        ("r1", 3, Value::from(1.0), Value::from(3.0)),
        ("blind", 0, Value::Null, Value::Null),
    ] {
        let (s, _, body) = call(&router, get(&format!("/api/runs/{id}/frames"))).await;
        assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&body));
        let v: Value = serde_json::from_slice(&body).expect("json");
        assert_eq!(v["count"], count, "{v}");
        assert_eq!(v["first_t"], first, "{v}");
        assert_eq!(v["last_t"], last, "{v}");
        assert_eq!(v["finished"], true, "{v}");
    }
    let (s, _, _) = call(&router, get("/api/runs/old/frames")).await;
    assert_eq!(s, StatusCode::NOT_FOUND, "no record");
    let (_, _, body) = call(&router, get("/api/runs/r1/frame.jpg?t=0.5")).await;
    let message = error(&body)["message"]
        .as_str()
        .expect("message")
        .to_string();
    assert!(
        message.contains("first is at 1 s"),
        "says where frames begin: {message}"
    );
    for t in ["NaN", "nan", "-1", "-0.5", "abc", "", "inf", "1e400", "2s"] {
        let (s, _, body) = call(&router, get(&format!("/api/runs/r1/frame.jpg?t={t}"))).await;
        assert_eq!(
            s,
            StatusCode::BAD_REQUEST,
            "t={t:?}: {}",
            String::from_utf8_lossy(&body)
        );
        let e = error(&body);
        assert_eq!(e["code"], "bad_request", "t={t:?}: {e}");
        assert_eq!(e["field"], "t", "t={t:?}: {e}");
    }
    let (s, _, body) = call(&router, get("/api/runs/r1/frame.jpg")).await;
    assert_eq!(s, StatusCode::BAD_REQUEST);
    assert_eq!(error(&body)["field"], "t");
    let _ = std::fs::remove_dir_all(&runs);
}

#[tokio::test]
async fn a_record_cut_short_still_answers_from_its_complete_chunks() {
    let runs = scratch("run_frames", "cut");
    let path = record_run(&runs, "r1", 3);
    let full = std::fs::read(&path).expect("read");
    let router = router(runs.clone());
    // Indexed once whole (cached), then cut: the cut file is indexed afresh.
    let (s, _, body) = call(&router, get("/api/runs/r1/frame.jpg?t=3")).await;
    assert_eq!((s, width(&body)), (StatusCode::OK, 32));

    // No summary section (what a power loss after the last chunk leaves).
    let data_end = summary_start(&full);
    std::fs::write(&path, &full[..data_end]).expect("cut");
    let (s, h, body) = call(&router, get("/api/runs/r1/frame.jpg?t=2.5")).await;
    assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&body));
    assert_eq!(width(&body), 24);
    assert_eq!(
        h[header::CACHE_CONTROL],
        "private, no-cache",
        "a record without its summary may still grow"
    );
    let (_, _, body) = call(&router, get("/api/runs/r1/frame.jpg?t=9")).await;
    assert_eq!(width(&body), 32, "every chunk is complete");

    // The last chunk cut in half: the frames before it still answer.
    std::fs::write(&path, &full[..data_end - 300]).expect("cut");
    let (s, _, body) = call(&router, get("/api/runs/r1/frame.jpg?t=9")).await;
    assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&body));
    assert_eq!(width(&body), 24, "the last whole frame");
    let (_, _, body) = call(&router, get("/api/runs/r1/frame.jpg?t=1.5")).await;
    assert_eq!(width(&body), 16);

    // Junk after the magic: a clear error, not a panic.
    let mut junk = MAGIC.to_vec();
    junk.extend(std::iter::repeat_n(0xAB, 4000));
    std::fs::write(&path, &junk).expect("junk");
    let (s, _, body) = call(&router, get("/api/runs/r1/frame.jpg?t=2")).await;
    assert_eq!(
        s,
        StatusCode::CONFLICT,
        "{}",
        String::from_utf8_lossy(&body)
    );
    let e = error(&body);
    assert!(
        e["message"].as_str().expect("message").contains("run.mcap"),
        "names the file: {e}"
    );
    // Not an MCAP file at all.
    std::fs::write(&path, b"not a record").expect("write");
    let (s, _, body) = call(&router, get("/api/runs/r1/frame.jpg?t=2")).await;
    assert_eq!(s, StatusCode::CONFLICT);
    assert!(error(&body)["message"]
        .as_str()
        .expect("message")
        .contains("not an MCAP file"));
    let _ = std::fs::remove_dir_all(&runs);
}
