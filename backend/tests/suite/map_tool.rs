//! The Map Tool's API through `app(state)`: preview, save (409 unless
//! overwrite), delete, plan, activate, import/export, and the validation
//! that refuses bad zones one by one without writing anything.

use crate::common::{repo, scratch};

use axum::body::Body;
use axum::http::{header, Request, StatusCode};
use axum::Router;
use backend::live::Live;
use backend::{app, AppState};
use http_body_util::BodyExt;
use serde_json::{json, Value};
use std::path::PathBuf;
use tower::ServiceExt;

const TOKEN: &str = "map-tool-token-0000";

async fn call(
    router: &Router,
    method: &str,
    path: &str,
    body: Option<Value>,
) -> (StatusCode, Value) {
    let req = Request::builder()
        .method(method)
        .uri(path)
        .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
        .header(header::CONTENT_TYPE, "application/json")
        .body(body.map_or_else(Body::empty, |b| Body::from(b.to_string())))
        .expect("request");
    let resp = router.clone().oneshot(req).await.expect("infallible");
    let status = resp.status();
    let bytes = resp.into_body().collect().await.expect("body").to_bytes();
    (
        status,
        serde_json::from_slice(&bytes).unwrap_or(Value::Null),
    )
}

fn bounds() -> Value {
    json!({"south": 39.780, "west": -119.990, "north": 39.805, "east": -119.955})
}

fn square(name: &str, margin: f64) -> Value {
    json!({"type": "Feature", "properties": {"name": name, "kind": "polygon", "margin_m": margin},
        "geometry": {"type": "Polygon", "coordinates": [[[-119.970, 39.790], [-119.965, 39.790], [-119.965, 39.794], [-119.970, 39.794], [-119.970, 39.790]]]}})
}

fn body(features: Vec<Value>) -> Value {
    json!({"zones": {"type": "FeatureCollection", "features": features}, "bounds": bounds(), "cell_m": 70})
}

fn router(maps: PathBuf) -> (Router, backend::live::LiveEnds) {
    let (live, ends) = Live::idle();
    (
        app(AppState::new(
            TOKEN,
            live,
            scratch("map-tool", "runs"),
            maps,
            None,
        )),
        ends,
    )
}

#[tokio::test]
async fn preview_save_conflict_overwrite_delete() {
    let maps = scratch("map-tool", "save");
    let (router, _ends) = router(maps.clone());
    let (s, p) = call(
        &router,
        "POST",
        "/api/maps/preview",
        Some(body(vec![square("pond", 0.0)])),
    )
    .await;
    assert_eq!(s, StatusCode::OK, "{p}");
    let blocked = p["blocked_cells"].as_u64().expect("count");
    assert!(
        blocked >= 6,
        "a 430x445 m square blocks at least 6 cells of 70 m: {p}"
    );
    let (_, wider) = call(
        &router,
        "POST",
        "/api/maps/preview",
        Some(body(vec![square("pond", 60.0)])),
    )
    .await;
    assert!(
        wider["blocked_cells"].as_u64().expect("count") > blocked,
        "a margin blocks more cells"
    );

    let (s, saved) = call(
        &router,
        "PUT",
        "/api/maps/pond",
        Some(body(vec![square("pond", 0.0)])),
    )
    .await;
    assert_eq!(s, StatusCode::CREATED, "{saved}");
    assert_eq!(
        saved["blocked"], p["blocked"],
        "the file's cells are exactly the preview's"
    );
    let on_disk = rover::planner::Map::load(maps.join("pond.json")).expect("a valid map file");
    assert_eq!(on_disk.grid.blocked_count() as u64, blocked);
    let (s, e) = call(
        &router,
        "PUT",
        "/api/maps/pond",
        Some(body(vec![square("pond", 0.0)])),
    )
    .await;
    assert_eq!(
        (s, e["error"]["code"].as_str()),
        (StatusCode::CONFLICT, Some("conflict"))
    );
    let (s, again) = call(
        &router,
        "PUT",
        "/api/maps/pond?overwrite=true",
        Some(body(vec![square("pond", 10.0)])),
    )
    .await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(again["version"], 2, "re-saving bumps the version");
    let leftovers: Vec<_> = std::fs::read_dir(&maps)
        .expect("dir")
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains("tmp"))
        .collect();
    assert!(leftovers.is_empty(), "no temporary files left behind");
    let (s, _) = call(&router, "DELETE", "/api/maps/pond", None).await;
    assert_eq!(s, StatusCode::NO_CONTENT);
    let (s, _) = call(&router, "DELETE", "/api/maps/pond", None).await;
    assert_eq!(s, StatusCode::NOT_FOUND);
}

#[tokio::test]
async fn invalid_zones_are_refused_one_by_one_and_nothing_is_written() {
    let maps = scratch("map-tool", "invalid");
    let (router, _ends) = router(maps.clone());
    let bowtie = json!({"type": "Feature", "properties": {"name": "bowtie", "kind": "polygon", "margin_m": 0},
        "geometry": {"type": "Polygon", "coordinates": [[[-119.97, 39.79], [-119.96, 39.80], [-119.96, 39.79], [-119.97, 39.80], [-119.97, 39.79]]]}});
    let far = json!({"type": "Feature", "properties": {"name": "far", "kind": "circle", "margin_m": 0, "radius_m": 30},
        "geometry": {"type": "Point", "coordinates": [-118.0, 41.0]}});
    let no_kind = json!({"type": "Feature", "properties": {"name": "what", "margin_m": 0}, "geometry": {"type": "Point", "coordinates": [-119.97, 39.79]}});
    for (features, expect_index) in [
        (vec![square("ok", 0.0), bowtie], 1),
        (vec![far], 0),
        (vec![no_kind], 0),
    ] {
        let (s, e) = call(&router, "PUT", "/api/maps/bad", Some(body(features))).await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{e}");
        assert_eq!(e["zones"][0]["index"], expect_index, "{e}");
        assert!(!maps.join("bad.json").exists(), "nothing written");
    }
    // Map-level problems: cell size, too many cells, two UTM zones, bad JSON.
    let mut b = body(vec![]);
    b["cell_m"] = json!(0.5);
    let (s, e) = call(&router, "POST", "/api/maps/preview", Some(b.clone())).await;
    assert_eq!(
        (s, e["error"]["field"].as_str()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("cell_m"))
    );
    b["cell_m"] = json!(1.0);
    b["bounds"] = json!({"south": 39.0, "west": -120.5, "north": 40.0, "east": -119.5});
    let (s, e) = call(&router, "POST", "/api/maps/preview", Some(b)).await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{e}");
    let mut b = body(vec![]);
    b["wobble"] = json!(1);
    let (s, e) = call(&router, "POST", "/api/maps/preview", Some(b)).await;
    assert_eq!(
        (s, e["error"]["field"].as_str()),
        (StatusCode::BAD_REQUEST, Some("wobble"))
    );
    let (s, _) = call(&router, "PUT", "/api/maps/..%2Fescape", Some(body(vec![]))).await;
    assert_eq!(s, StatusCode::BAD_REQUEST);
}

#[tokio::test]
async fn plan_reports_paths_moved_ends_and_no_path() {
    let maps = scratch("map-tool", "plan");
    std::fs::copy(repo("maps/white_lake.json"), maps.join("white_lake.json")).expect("copy");
    let (router, _ends) = router(maps);
    let (s, p) = call(
        &router,
        "POST",
        "/api/plan",
        Some(
            json!({"map": "white_lake", "from": [39.7905, -119.9730], "to": [39.7975, -119.9660]}),
        ),
    )
    .await;
    assert_eq!(s, StatusCode::OK, "{p}");
    assert!(p["length_m"].as_f64().expect("length") > 1000.0);
    assert!(p["start_moved"].is_null());
    // A goal on the no-go line itself: planned to the nearest free cell, said plainly.
    let map = rover::planner::Map::load(repo("maps/white_lake.json")).expect("map");
    let blocked = (0..map.grid.width())
        .flat_map(|x| (0..map.grid.height()).map(move |y| rover::planner::Cell::new(x, y)))
        .find(|c| map.grid.is_blocked(*c))
        .expect("a blocked cell");
    let inside = map
        .zone
        .to_lat_lon(map.cell_center(blocked))
        .expect("lat/lon");
    let (s, p) = call(&router, "POST", "/api/plan", Some(json!({"map": "white_lake", "from": [39.7905, -119.9730], "to": [inside.lat, inside.lon]}))).await;
    assert_eq!(s, StatusCode::OK, "{p}");
    assert!(p["goal_moved"].is_array(), "{p}");
    let (s, e) = call(
        &router,
        "POST",
        "/api/plan",
        Some(json!({"map": "white_lake", "from": [39.7905, -119.9730], "to": [10.0, 10.0]})),
    )
    .await;
    assert_eq!(
        (s, e["error"]["code"].as_str()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("goal_off_map"))
    );
    let (s, _) = call(
        &router,
        "POST",
        "/api/plan",
        Some(json!({"map": "atlantis", "from": [0, 0], "to": [0, 0]})),
    )
    .await;
    assert_eq!(s, StatusCode::NOT_FOUND);
}

#[tokio::test]
async fn activate_hands_the_map_to_the_running_controller() {
    let maps = scratch("map-tool", "activate");
    std::fs::copy(repo("maps/white_lake.json"), maps.join("white_lake.json")).expect("copy");
    let (router, ends) = router(maps);
    let (s, a) = call(&router, "POST", "/api/maps/white_lake/activate", None).await;
    assert_eq!(s, StatusCode::ACCEPTED, "{a}");
    match ends.commands.try_recv().expect("a command") {
        rover::mission::MissionCommand::SetMap(m, name) => assert_eq!(
            (name.as_str(), m.version),
            ("white_lake", a["version"].as_u64().expect("v"))
        ),
        other => panic!("{other:?}"),
    }
    let (s, _) = call(&router, "POST", "/api/maps/nope/activate", None).await;
    assert_eq!(s, StatusCode::NOT_FOUND);
}

#[tokio::test]
async fn import_and_export_geojson_and_plan() {
    let maps = scratch("map-tool", "io");
    std::fs::copy(repo("maps/white_lake.json"), maps.join("white_lake.json")).expect("copy");
    let (router, _ends) = router(maps);
    for format in ["geojson", "plan"] {
        let req = Request::get(format!("/api/maps/white_lake/export?format={format}"))
            .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
            .body(Body::empty())
            .expect("request");
        let resp = router.clone().oneshot(req).await.expect("infallible");
        assert_eq!(resp.status(), StatusCode::OK);
        assert!(resp.headers()[header::CONTENT_DISPOSITION]
            .to_str()
            .expect("ascii")
            .contains(&format!("white_lake.{format}")));
        let text = resp.into_body().collect().await.expect("body").to_bytes();
        let req = Request::post(format!("/api/maps/import?format={format}"))
            .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
            .body(Body::from(text))
            .expect("request");
        let resp = router.clone().oneshot(req).await.expect("infallible");
        assert_eq!(resp.status(), StatusCode::OK, "{format}");
        let v: Value =
            serde_json::from_slice(&resp.into_body().collect().await.expect("body").to_bytes())
                .expect("json");
        assert_eq!(
            v["zones"]["features"].as_array().expect("features").len(),
            1,
            "{format}: {v}"
        );
        assert!(v["bounds"].is_object(), "{format}");
    }
    let req = Request::post("/api/maps/import")
        .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
        .body(Body::from("GPX? no."))
        .expect("request");
    let resp = router.clone().oneshot(req).await.expect("infallible");
    assert_eq!(resp.status(), StatusCode::UNPROCESSABLE_ENTITY);
}

/// Runs `n` more ticks of a stepped mission and returns how many the loop
/// has finished (the wait blocks, so it runs off the async workers).
async fn step(stepper: &rover::stepper::Stepper, n: u64) -> u64 {
    let s = stepper.clone();
    tokio::task::spawn_blocking(move || s.step(n, std::time::Duration::from_secs(60)))
        .await
        .expect("join")
        .unwrap_or_else(|e| panic!("{e}"))
}

/// The mission on a stepped clock, so "the next tick" is exact whatever
/// the machine's load: the map is activated between two ticks, the loop
/// applies it on the next one, and the planner has re-planned on it by the
/// tick after that at the latest.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_activated_map_is_planned_on_by_the_tick_after_it_is_applied() {
    let maps = scratch("map-tool", "live");
    let (scenario, config) = (
        rover::sim::Scenario::load(&repo("scenarios/white_lake.toml")).expect("scenario"),
        rover::controller::config::RoverConfig::load(&repo("configs/gps_cmps_beacon.toml"))
            .expect("config"),
    );
    let dt = 1.0 / config.controller.tick_hz;
    let stepper = rover::stepper::Stepper::new();
    let opts = rover::mission::RunOptions {
        runs_dir: scratch("map-tool", "live-runs"),
        stepper: Some(stepper.clone()),
        ..Default::default()
    };
    let (live, handle) = backend::live::spawn_sim(scenario, config, opts).expect("spawn");
    let router = app(AppState::new(
        TOKEN,
        live.clone(),
        scratch("map-tool", "live-runs2"),
        maps.clone(),
        None,
    ));
    // Run until the rover is on its way (the beacon GOOD, a plan made):
    // White Lake's beacon needs about 560 s of mission time.
    let mut ticks = 0;
    while live.telemetry.borrow().planner.status != "ok" {
        assert!(
            ticks < 20_000,
            "no plan in {ticks} ticks: {:?}",
            live.telemetry.borrow().planner
        );
        ticks = step(&stepper, 100).await;
    }
    let first_plan = live.telemetry.borrow().clone();
    // A new no-go line across the way, saved and activated between ticks.
    let wall = json!({"type": "Feature", "properties": {"name": "new wall", "kind": "line", "margin_m": 10, "width_m": 10},
        "geometry": {"type": "LineString", "coordinates": [[-119.9735, 39.7925], [-119.9640, 39.7925]]}});
    let (s, saved) = call(&router, "PUT", "/api/maps/rerouted", Some(json!({
        "zones": {"type": "FeatureCollection", "features": [wall]},
        "bounds": {"south": 39.780, "west": -119.990, "north": 39.810, "east": -119.950}, "cell_m": 70}))).await;
    assert_eq!(s, StatusCode::CREATED, "{saved}");
    let (s, _) = call(&router, "POST", "/api/maps/rerouted/activate", None).await;
    assert_eq!(s, StatusCode::ACCEPTED);
    assert_eq!(
        live.telemetry.borrow().t,
        first_plan.t,
        "nothing ticks between grants"
    );
    // The next tick applies it.
    step(&stepper, 1).await;
    let applied = live.telemetry.borrow().clone();
    assert_eq!(
        applied.map.as_ref().map(|m| m.name.as_str()),
        Some("rerouted"),
        "the tick after the POST runs on the new map"
    );
    // Planned on it by the following tick at the latest.
    step(&stepper, 1).await;
    let t = live.telemetry.borrow().clone();
    let planned_at = t.t - t.planner.age_s.expect("a plan");
    assert!(
        planned_at >= applied.t - 1e-9,
        "the plan at {planned_at:.1} s predates the map applied at {:.1} s: {:?}",
        applied.t,
        t.planner
    );
    assert!(
        (planned_at - applied.t) / dt <= 1.0 + 1e-9,
        "re-planned {:.0} ticks after the map was applied",
        (planned_at - applied.t) / dt
    );
    assert_eq!(t.planner.status, "ok", "{:?}", t.planner);
    // Every leg of the new route stays out of the new cells.
    let map = rover::planner::Map::load(maps.join("rerouted.json")).expect("saved map");
    let legs = |path: &[[f64; 2]]| -> Vec<rover::geo::Point> {
        path.iter()
            .map(|p| {
                map.zone
                    .to_point(rover::geo::LatLon::new(p[0], p[1]))
                    .expect("utm")
            })
            .collect()
    };
    let crosses = |pts: &[rover::geo::Point]| {
        pts.windows(2)
            .any(|w| map.segment_crosses_blocked(w[0], w[1]))
    };
    assert!(
        !crosses(&legs(&t.planner.path)),
        "the route crosses the new zone"
    );
    live.command(rover::mission::MissionCommand::Abort);
    stepper.release();
    let _ = tokio::task::spawn_blocking(move || handle.join()).await;
}
