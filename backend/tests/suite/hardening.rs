//! The ground station under hostile or careless clients (issue 13): the
//! security headers on every answer, zone names and map limits refused
//! with 422 naming what, commands that do not apply refused with 409 and
//! their reason, and a map that does not hold the rover or the flag
//! refused before the controller plans on it.

use crate::common::{call, repo, scratch};

use axum::body::Body;
use axum::http::{header, Request, StatusCode};
use axum::Router;
use backend::live::{Live, LiveEnds};
use backend::{app, AppState};
use rover::controller::telemetry::{RoverTelemetry, Telemetry};
use serde_json::{json, Value};
use std::sync::Arc;

const TOKEN: &str = "hardening-token-0123";

fn router(name: &str) -> (Router, LiveEnds, std::path::PathBuf) {
    let (live, ends) = Live::idle();
    let maps = scratch("hardening", name);
    let state = AppState::new(
        TOKEN,
        live,
        scratch("hardening", "runs"),
        maps.clone(),
        None,
    );
    (app(state), ends, maps)
}

fn request(method: &str, path: &str, body: Option<Value>) -> Request<Body> {
    Request::builder()
        .method(method)
        .uri(path)
        .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
        .header(header::CONTENT_TYPE, "application/json")
        .body(body.map_or_else(Body::empty, |b| Body::from(b.to_string())))
        .expect("request")
}

async fn send(
    router: &Router,
    method: &str,
    path: &str,
    body: Option<Value>,
) -> (StatusCode, Value) {
    let (s, _, bytes) = call(router, request(method, path, body)).await;
    (s, serde_json::from_slice(&bytes).unwrap_or(Value::Null))
}

fn bounds() -> Value {
    json!({"south": 39.780, "west": -119.990, "north": 39.805, "east": -119.955})
}

fn polygon(name: &str, ring: Vec<[f64; 2]>) -> Value {
    json!({"type": "Feature", "properties": {"name": name, "kind": "polygon", "margin_m": 0},
        "geometry": {"type": "Polygon", "coordinates": [ring]}})
}

fn square(name: &str) -> Value {
    polygon(
        name,
        vec![
            [-119.970, 39.790],
            [-119.965, 39.790],
            [-119.965, 39.794],
            [-119.970, 39.794],
        ],
    )
}

fn map_body(features: Vec<Value>, cell_m: f64) -> Value {
    json!({"zones": {"type": "FeatureCollection", "features": features}, "bounds": bounds(), "cell_m": cell_m})
}

#[tokio::test]
async fn every_response_carries_the_security_headers() {
    let (router, _ends, _) = router("headers");
    let plain = |path: &str| Request::get(path).body(Body::empty()).expect("req");
    for (req, what) in [
        (plain("/"), "the console page"),
        (plain("/console/main.js"), "a script"),
        (plain("/nope.html"), "a 404 page"),
        (plain("/api/health"), "health"),
        (plain("/api/telemetry"), "a 401"),
        (request("GET", "/api/telemetry", None), "the API"),
    ] {
        let (s, h, _) = call(&router, req).await;
        let csp = h
            .get(header::CONTENT_SECURITY_POLICY)
            .unwrap_or_else(|| panic!("{what} ({s}): no CSP"))
            .to_str()
            .expect("ascii");
        assert!(csp.contains("default-src 'self'"), "{what}: {csp}");
        assert!(
            csp.contains("script-src 'self'") && !csp.contains("script-src 'self' 'unsafe"),
            "{what}: {csp}"
        );
        assert!(csp.contains("frame-ancestors 'none'"), "{what}: {csp}");
        assert_eq!(h[header::X_CONTENT_TYPE_OPTIONS], "nosniff", "{what}");
        assert_eq!(h[header::REFERRER_POLICY], "no-referrer", "{what}");
    }
}

#[tokio::test]
async fn the_pages_have_no_inline_script() {
    for page in ["index.html", "map-tool.html", "calibration.html"] {
        let html = std::fs::read_to_string(repo(&format!("web/{page}"))).expect("page");
        for (i, tag) in html.match_indices("<script").map(|(i, _)| (i, &html[i..])) {
            let open = &tag[..tag.find('>').expect("closed tag")];
            assert!(open.contains("src="), "{page} at {i}: inline script {open}");
        }
        let lower = html.to_lowercase();
        for attr in [
            " onclick=",
            " onload=",
            " onerror=",
            " onchange=",
            "javascript:",
        ] {
            assert!(!lower.contains(attr), "{page}: inline handler {attr}");
        }
    }
}

#[tokio::test]
async fn zone_names_are_printable_and_at_most_64_characters() {
    let (router, _ends, maps) = router("names");
    let hostile = "<img src=x onerror=\"window.__pwned=1\">";
    let (s, v) = send(
        &router,
        "PUT",
        "/api/maps/hostile",
        Some(map_body(vec![square(hostile)], 70.0)),
    )
    .await;
    assert_eq!(s, StatusCode::CREATED, "{v}");
    let (_, saved) = send(&router, "GET", "/api/maps/hostile", None).await;
    assert_eq!(
        saved["zones"]["features"][0]["properties"]["name"], hostile,
        "stored as typed"
    );

    for (name, what) in [
        ("x".repeat(65), "65 characters"),
        ("bell\u{7}".to_string(), "a control character"),
        ("line\nbreak".to_string(), "a newline"),
    ] {
        let (s, v) = send(
            &router,
            "POST",
            "/api/maps/preview",
            Some(map_body(vec![square(&name)], 70.0)),
        )
        .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{what}: {v}");
        assert_eq!(v["error"]["field"], "zones[0].name", "{what}: {v}");
        // Imports are held to the same rule.
        let file = json!({"type": "FeatureCollection", "features": [square(&name)]});
        let req = Request::post("/api/maps/import?format=geojson")
            .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
            .body(Body::from(file.to_string()))
            .expect("req");
        let (s, _, body) = call(&router, req).await;
        let v: Value = serde_json::from_slice(&body).expect("json");
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "import, {what}: {v}");
        assert!(
            v["error"]["message"]
                .as_str()
                .expect("msg")
                .contains("name"),
            "{v}"
        );
    }
    assert!(!maps.join("x.json").exists());
}

#[tokio::test]
async fn map_limits_are_422_naming_the_limit() {
    let (router, _ends, _) = router("limits");
    // Vertices per zone: a 2001-point ring (a fine circle of points).
    let ring: Vec<[f64; 2]> = (0..2001)
        .map(|i| {
            let a = f64::from(i) / 2001.0 * std::f64::consts::TAU;
            [-119.97 + 0.003 * a.cos(), 39.792 + 0.002 * a.sin()]
        })
        .collect();
    let (s, v) = send(
        &router,
        "POST",
        "/api/maps/preview",
        Some(map_body(vec![polygon("fine", ring)], 70.0)),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert_eq!(v["error"]["field"], "zones[0]");
    assert!(
        v["error"]["message"]
            .as_str()
            .expect("msg")
            .contains("2000 allowed per zone"),
        "{v}"
    );

    // Rasterising work: 40 zones each covering the whole 2 M-cell map at
    // 2 m cells is more cell tests than allowed, refused before any is done.
    let whole = vec![
        [-119.995, 39.775],
        [-119.950, 39.775],
        [-119.950, 39.810],
        [-119.995, 39.810],
    ];
    let zones: Vec<Value> = (0..40)
        .map(|i| polygon(&format!("all {i}"), whole.clone()))
        .collect();
    let (s, v) = send(
        &router,
        "POST",
        "/api/maps/preview",
        Some(map_body(zones, 2.0)),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert_eq!(v["error"]["field"], "zones", "{v}");
    assert!(
        v["error"]["message"]
            .as_str()
            .expect("msg")
            .contains("cell tests"),
        "{v}"
    );
}

#[tokio::test]
async fn commands_that_do_not_apply_are_409_with_the_reason() {
    let (router, ends, _) = router("commands");
    let post = |path: &'static str| {
        let router = router.clone();
        async move { send(&router, "POST", path, None).await }
    };
    let expect = [
        ("/api/mission/resume", 409, "not started"),
        ("/api/mission/start", 202, ""),
        ("/api/mission/start", 409, "already started"),
        ("/api/mission/resume", 409, "not paused"),
        ("/api/estop/clear", 409, "not latched"),
        ("/api/estop", 202, ""),
        ("/api/estop", 202, ""),
        ("/api/mission/resume", 409, "E-STOP is latched"),
        ("/api/estop/clear", 202, ""),
        ("/api/mission/pause", 409, "already paused"),
        ("/api/mission/resume", 202, ""),
        ("/api/mission/pause", 202, ""),
        ("/api/mission/abort", 202, ""),
    ];
    for (path, status, reason) in expect {
        let (s, v) = post(path).await;
        assert_eq!(s.as_u16(), status, "{path}: {v}");
        if status == 409 {
            assert_eq!(v["error"]["code"], "conflict");
            let msg = v["error"]["message"].as_str().expect("message");
            assert!(msg.contains(reason), "{path}: {msg}");
        }
    }
    // Only what applied reached the loop, in order.
    let got: Vec<String> = ends.commands.try_iter().map(|c| format!("{c:?}")).collect();
    assert_eq!(
        got,
        [
            "Start",
            "Estop",
            "Estop",
            "EstopClear",
            "Resume",
            "Pause",
            "Abort"
        ]
    );
}

#[tokio::test]
async fn a_map_without_the_rover_or_the_flag_is_not_activated() {
    let (router, ends, maps) = router("activate");
    std::fs::copy(repo("maps/white_lake.json"), maps.join("white_lake.json")).expect("copy");
    let inside = (39.795, -119.97);
    let outside = (39.70, -119.97);
    let publish = |rover: (f64, f64), flag: (f64, f64)| {
        ends.telemetry.send_replace(Arc::new(Telemetry {
            rover: Some(RoverTelemetry {
                lat: rover.0,
                lon: rover.1,
                easting: 0.0,
                northing: 0.0,
                bearing_deg: 0.0,
                speed_mps: 0.0,
            }),
            flag: Some([flag.0, flag.1]),
            ..Telemetry::default()
        }));
    };
    for (rover, flag, status, named) in [
        (outside, inside, 409, "rover"),
        (inside, outside, 409, "flag"),
        (outside, outside, 409, "rover,flag"),
        (inside, inside, 202, ""),
    ] {
        publish(rover, flag);
        let (s, v) = send(&router, "POST", "/api/maps/white_lake/activate", None).await;
        assert_eq!(s.as_u16(), status, "{v}");
        if status == 409 {
            assert_eq!(v["error"]["field"], named, "{v}");
            assert!(
                v["error"]["message"]
                    .as_str()
                    .expect("msg")
                    .contains("does not contain"),
                "{v}"
            );
            assert!(ends.commands.try_recv().is_err(), "nothing sent");
        } else {
            assert!(matches!(
                ends.commands.try_recv(),
                Ok(rover::mission::MissionCommand::SetMap(..))
            ));
        }
    }
}

/// Serves `router` with `limits` on a loopback port; returns the address
/// and the connection count.
async fn listen(
    router: Router,
    limits: backend::listen::Limits,
) -> (std::net::SocketAddr, Arc<backend::listen::ConnectionCount>) {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let count = Arc::new(backend::listen::ConnectionCount::default());
    tokio::spawn(backend::listen::serve_counted(
        listener,
        router,
        limits,
        count.clone(),
        std::future::pending(),
    ));
    (addr, count)
}

/// Reads until the peer closes; what it sent.
async fn read_to_close(tcp: &mut tokio::net::TcpStream) -> String {
    use tokio::io::AsyncReadExt;
    let mut out = Vec::new();
    let _ = tcp.read_to_end(&mut out).await;
    String::from_utf8_lossy(&out).into_owned()
}

#[tokio::test(start_paused = true)]
async fn slow_headers_and_idle_keep_alive_are_closed_on_paused_time() {
    use tokio::io::AsyncWriteExt;
    let (router, _ends, _) = router("timeouts");
    let limits = backend::listen::Limits {
        header_timeout: std::time::Duration::from_secs(10),
        ..Default::default()
    };
    let (addr, count) = listen(router, limits).await;
    // Half a request head, then silence: closed when the timer runs out.
    let mut slow = tokio::net::TcpStream::connect(addr).await.expect("connect");
    slow.write_all(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n")
        .await
        .expect("write");
    let before = tokio::time::Instant::now();
    let got = read_to_close(&mut slow).await;
    assert!(
        !got.contains("200 OK"),
        "no answer to half a request: {got}"
    );
    assert!(
        before.elapsed() >= std::time::Duration::from_secs(10),
        "closed by the timer, not before"
    );
    // A whole request is answered, then the idle connection is closed too.
    let mut idle = tokio::net::TcpStream::connect(addr).await.expect("connect");
    idle.write_all(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        .await
        .expect("write");
    let before = tokio::time::Instant::now();
    let got = read_to_close(&mut idle).await;
    assert!(got.starts_with("HTTP/1.1 200 OK"), "{got}");
    assert!(
        before.elapsed() >= std::time::Duration::from_secs(10),
        "kept alive until idle too long"
    );
    tokio::task::yield_now().await;
    assert_eq!(count.open(), 0, "both places given back");
}

/// A request that is being answered and stays so: its head is read and
/// its handler waits for a body that never comes.
async fn hold_busy(addr: std::net::SocketAddr) -> tokio::net::TcpStream {
    use tokio::io::AsyncWriteExt;
    let mut tcp = tokio::net::TcpStream::connect(addr).await.expect("connect");
    tcp.write_all(
        format!(
            "POST /api/estop HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer {TOKEN}\r\n\
             Content-Type: application/json\r\nContent-Length: 2\r\n\r\n"
        )
        .as_bytes(),
    )
    .await
    .expect("write");
    tcp
}

#[tokio::test]
async fn at_the_caps_a_new_request_takes_an_idle_place_and_busy_ones_are_kept() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let (router, _ends, _) = router("caps");
    let limits = backend::listen::Limits {
        max_per_peer: 2,
        max_connections: 10,
        ..Default::default()
    };
    let (addr, count) = listen(router, limits).await;
    let mut busy = hold_busy(addr).await;
    while count.answering() < 1 {
        tokio::task::yield_now().await;
    }
    let mut idle = tokio::net::TcpStream::connect(addr).await.expect("connect");
    while count.open() < 2 {
        tokio::task::yield_now().await;
    }
    // The per-peer cap is reached: the newcomer (an E-STOP, say) is served
    // in the place of the connection that had sent nothing.
    let mut third = tokio::net::TcpStream::connect(addr).await.expect("connect");
    third
        .write_all(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
        .await
        .expect("write");
    let got = read_to_close(&mut third).await;
    assert!(got.starts_with("HTTP/1.1 200 OK"), "{got}");
    assert_eq!(read_to_close(&mut idle).await, "", "the idle one is closed");
    // With every place being answered, one more is closed unanswered.
    while count.open() > 1 {
        tokio::task::yield_now().await;
    }
    let mut busy2 = hold_busy(addr).await;
    while count.answering() < 2 {
        tokio::task::yield_now().await;
    }
    let mut fourth = tokio::net::TcpStream::connect(addr).await.expect("connect");
    let _ = fourth
        .write_all(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        .await;
    let got = read_to_close(&mut fourth).await;
    assert!(
        got.is_empty(),
        "every place busy: closed unanswered, got {got}"
    );
    // The busy ones were kept and are answered.
    for tcp in [&mut busy, &mut busy2] {
        tcp.write_all(b"{}").await.expect("body");
        let mut out = vec![0u8; 12];
        tcp.read_exact(&mut out).await.expect("read");
        assert_eq!(out, b"HTTP/1.1 202", "{}", String::from_utf8_lossy(&out));
    }
}

/// Under a flood, places turn over faster than a new connection's task
/// first runs: here the E-STOP and ten idle connections wait in the listen
/// queue before the server starts, and it accepts all of them before any
/// connection's task runs. The E-STOP's whole head is in its socket when
/// it is accepted, so the idlers push out each other, never it. (Without
/// that, the third idler takes the E-STOP's place, and whether the E-STOP
/// is answered is the toss of tokio's select: eight rounds make it sure.)
#[tokio::test]
async fn an_estop_waiting_unread_is_not_pushed_out_by_a_flood() {
    use tokio::io::AsyncWriteExt;
    for round in 0..8 {
        let (router, _ends, _) = router("flood");
        let limits = backend::listen::Limits {
            max_per_peer: 3,
            max_connections: 10,
            ..Default::default()
        };
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
            .await
            .expect("bind");
        let addr = listener.local_addr().expect("addr");
        let mut estop = tokio::net::TcpStream::connect(addr).await.expect("connect");
        estop
            .write_all(
                format!(
                    "POST /api/estop HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer {TOKEN}\r\n\
                     Content-Type: application/json\r\nContent-Length: 2\r\nConnection: close\r\n\r\n{{}}"
                )
                .as_bytes(),
            )
            .await
            .expect("write");
        let mut crowd = Vec::new();
        for _ in 0..10 {
            crowd.push(tokio::net::TcpStream::connect(addr).await.expect("connect"));
        }
        let count = Arc::new(backend::listen::ConnectionCount::default());
        let server = tokio::spawn(backend::listen::serve_counted(
            listener,
            router,
            limits,
            count,
            std::future::pending(),
        ));
        let got = read_to_close(&mut estop).await;
        assert!(
            got.starts_with("HTTP/1.1 202"),
            "round {round}: the E-STOP was not answered: {got:?}"
        );
        server.abort();
    }
}

const VIEWER: &str = "viewer-token-98765";

fn with_token(method: &str, path: &str, token: &str) -> Request<Body> {
    Request::builder()
        .method(method)
        .uri(path)
        .header(header::AUTHORIZATION, format!("bearer {token}"))
        .header(header::CONTENT_TYPE, "application/json")
        .body(Body::empty())
        .expect("request")
}

#[tokio::test]
async fn a_viewer_watches_and_presses_estop_and_nothing_else() {
    let (live, ends) = Live::idle();
    live.set_wait_for_start(false);
    let state = AppState::new(
        TOKEN,
        live,
        scratch("hardening", "roles-runs"),
        repo("maps"),
        None,
    )
    .with_viewer_token(Some(VIEWER));
    let router = app(state);
    for path in [
        "/api/telemetry",
        "/api/runs",
        "/api/maps",
        "/api/maps/white_lake",
    ] {
        let (s, _, _) = call(&router, with_token("GET", path, VIEWER)).await;
        assert_eq!(s, StatusCode::OK, "viewer reads {path}");
    }
    let (s, _, body) = call(&router, with_token("GET", "/api/session", VIEWER)).await;
    assert_eq!(
        (
            s,
            serde_json::from_slice::<Value>(&body).expect("json")["role"].clone()
        ),
        (StatusCode::OK, json!("viewer"))
    );
    let (s, _, _) = call(&router, with_token("POST", "/api/estop", VIEWER)).await;
    assert_eq!(s, StatusCode::ACCEPTED, "E-STOP is open to viewers");
    for (method, path) in [
        ("POST", "/api/estop/clear"),
        ("POST", "/api/mission/pause"),
        ("POST", "/api/mission/abort"),
        ("POST", "/api/maps/white_lake/activate"),
        ("PUT", "/api/maps/estop"),
        ("PUT", "/api/calibration"),
        ("POST", "/api/plan"),
    ] {
        let (s, _, body) = call(&router, with_token(method, path, VIEWER)).await;
        assert_eq!(s, StatusCode::FORBIDDEN, "viewer {method} {path}");
        assert_eq!(
            serde_json::from_slice::<Value>(&body).expect("json")["error"]["code"],
            "forbidden"
        );
    }
    // Only the E-STOP got through; the operator clears it.
    assert_eq!(
        format!("{:?}", ends.commands.try_recv().expect("estop")),
        "Estop"
    );
    assert!(ends.commands.try_recv().is_err());
    let (s, _, _) = call(&router, with_token("POST", "/api/estop/clear", TOKEN)).await;
    assert_eq!(s, StatusCode::ACCEPTED);
    let (s, _, body) = call(&router, with_token("GET", "/api/session", TOKEN)).await;
    assert_eq!(
        (
            s,
            serde_json::from_slice::<Value>(&body).expect("json")["role"].clone()
        ),
        (StatusCode::OK, json!("operator"))
    );
    // A wrong token is still 401, and the `/?token=` exchange takes either.
    let (s, _, _) = call(
        &router,
        with_token("GET", "/api/telemetry", "nope-nope-nope"),
    )
    .await;
    assert_eq!(s, StatusCode::UNAUTHORIZED);
    let (s, h, _) = call(
        &router,
        Request::get(format!("/?token={VIEWER}"))
            .body(Body::empty())
            .expect("req"),
    )
    .await;
    assert_eq!(s, StatusCode::SEE_OTHER);
    let cookie = h[header::SET_COOKIE].to_str().expect("ascii");
    assert!(
        cookie.contains(VIEWER) && !cookie.contains("Secure"),
        "{cookie}"
    );
}

#[tokio::test]
async fn cross_site_changes_and_foreign_hosts_are_refused() {
    let (live, ends) = Live::idle();
    live.set_wait_for_start(false);
    let state = AppState::new(
        TOKEN,
        live,
        scratch("hardening", "xsite-runs"),
        repo("maps"),
        None,
    )
    .with_allowed_hosts(vec!["rover.local".into()]);
    let router = app(state);
    let cookie = format!("comeback_token={TOKEN}");
    let req = |host: &str, origin: Option<&str>, content_type: Option<&str>, console: bool| {
        let mut b = Request::post("/api/estop")
            .header(header::HOST, host)
            .header(header::COOKIE, cookie.clone());
        if let Some(o) = origin {
            b = b.header(header::ORIGIN, o);
        }
        if let Some(c) = content_type {
            b = b.header(header::CONTENT_TYPE, c);
        }
        if console {
            b = b.header("X-Comeback", "console");
        }
        b.body(Body::from("{}")).expect("req")
    };
    let code =
        |body: &[u8]| serde_json::from_slice::<Value>(body).expect("json")["error"]["code"].clone();
    // A form from another site: text/plain, foreign Origin.
    let (s, _, b) = call(
        &router,
        req(
            "127.0.0.1:8080",
            Some("http://evil.example"),
            Some("text/plain"),
            false,
        ),
    )
    .await;
    assert_eq!(
        (s, code(&b)),
        (StatusCode::FORBIDDEN, json!("cross_origin"))
    );
    // No Origin (an old client) but not JSON either: refused.
    let (s, _, b) = call(
        &router,
        req("127.0.0.1:8080", None, Some("text/plain"), false),
    )
    .await;
    assert_eq!(
        (s, code(&b)),
        (StatusCode::UNSUPPORTED_MEDIA_TYPE, json!("needs_json"))
    );
    // A DNS name pointed at the rover.
    let (s, _, b) = call(
        &router,
        req("evil.example:8080", None, Some("application/json"), false),
    )
    .await;
    assert_eq!(
        (s, code(&b)),
        (StatusCode::MISDIRECTED_REQUEST, json!("bad_host"))
    );
    assert!(
        ends.commands.try_recv().is_err(),
        "none of those reached the loop"
    );
    // The console itself: same origin, JSON or its header; an allowed name.
    for r in [
        req(
            "127.0.0.1:8080",
            Some("http://127.0.0.1:8080"),
            Some("application/json"),
            false,
        ),
        req(
            "rover.local:8080",
            Some("https://rover.local:8080"),
            None,
            true,
        ),
        req(
            "localhost:8080",
            None,
            Some("Application/JSON; charset=utf-8"),
            false,
        ),
    ] {
        let (s, _, b) = call(&router, r).await;
        assert_eq!(s, StatusCode::ACCEPTED, "{}", String::from_utf8_lossy(&b));
    }
    // The WebSocket upgrade checks Origin too.
    let ws = Request::get("/api/ws")
        .header(header::HOST, "127.0.0.1:8080")
        .header(header::COOKIE, cookie.clone())
        .header(header::ORIGIN, "http://evil.example")
        .header(header::UPGRADE, "websocket")
        .header(header::CONNECTION, "upgrade")
        .header(header::SEC_WEBSOCKET_VERSION, "13")
        .header(header::SEC_WEBSOCKET_KEY, "dGhlIHNhbXBsZSBub25jZQ==")
        .body(Body::empty())
        .expect("req");
    let (s, _, b) = call(&router, ws).await;
    assert_eq!(
        (s, code(&b)),
        (StatusCode::FORBIDDEN, json!("cross_origin"))
    );
}
