//! Exports made from a run record: a GPX 1.1 track (Mission Planner's and
//! every GPS tool's format), KML for Google Earth and a CSV of the
//! telemetry, one row per tick. The columns are documented in
//! docs/runs.md and listed in `CSV_COLUMNS`.

use super::reader::RunRecord;
use super::topics;
use serde_json::Value;
use std::fmt::Write;

/// One tick of the track: the telemetry joined with the tick's readings.
#[derive(Debug, Clone)]
struct Row {
    log_time: u64,
    telemetry: Value,
    input: Option<Value>,
    output: Option<Value>,
}

fn rows(record: &RunRecord) -> Vec<Row> {
    let inputs: Vec<Value> = record.json(topics::INPUT).map(|(_, v)| v).collect();
    let outputs: Vec<Value> = record.json(topics::OUTPUT).map(|(_, v)| v).collect();
    record
        .json(topics::TELEMETRY)
        .enumerate()
        .map(|(i, (log_time, telemetry))| Row {
            log_time,
            telemetry,
            input: inputs.get(i).cloned(),
            output: outputs.get(i).cloned(),
        })
        .collect()
}

fn f(v: &Value) -> Option<f64> {
    v.as_f64()
}

/// RFC 3339 UTC with milliseconds, from ns since the Unix epoch.
fn iso(ns: u64) -> String {
    let t = std::time::UNIX_EPOCH + std::time::Duration::from_nanos(ns);
    humantime::format_rfc3339_millis(t).to_string()
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A point of the rover's estimated track.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackPoint {
    pub lat: f64,
    pub lon: f64,
    pub ele: f64,
    pub log_time: u64,
    pub behavior: Option<u8>,
}

/// A named point: the CanSat estimate, the pickup, the flag.
#[derive(Debug, Clone, PartialEq)]
pub struct Waypoint {
    pub name: &'static str,
    pub lat: f64,
    pub lon: f64,
    pub ele: f64,
    pub log_time: Option<u64>,
}

/// The estimated track, at most one point a mission second plus every
/// change of behaviour, split into one segment per abstract behaviour
/// phase (ticks with no active behaviour are left out).
pub fn track(record: &RunRecord) -> (Vec<Vec<TrackPoint>>, Vec<Waypoint>) {
    let ground = record.mission.as_ref().map_or(0.0, |m| m.ground_alt_m);
    let mut segments: Vec<Vec<TrackPoint>> = Vec::new();
    let mut last_t: Option<f64> = None;
    let mut cansat = None;
    let mut pickup = None;
    let mut flag = None;
    let mut current_behavior: Option<Option<u8>> = None;
    let mut last_pos = None;
    for row in rows(record) {
        let tel = &row.telemetry;
        let t = f(&tel["t"]).unwrap_or(0.0);
        let behavior = tel["active_behavior"].as_u64().map(|b| b as u8);
        let ele = row
            .input
            .as_ref()
            .and_then(|i| f(&i["sensors"]["gps"]["value"]["alt_m"]))
            .unwrap_or(ground);
        let pos = match (f(&tel["rover"]["lat"]), f(&tel["rover"]["lon"])) {
            (Some(lat), Some(lon)) => Some((lat, lon)),
            _ => None,
        };
        if let (Some(lat), Some(lon)) = (f(&tel["beacon"]["lat"]), f(&tel["beacon"]["lon"])) {
            let alt = f(&tel["beacon"]["alt_m"]).unwrap_or(ground);
            cansat = Some((lat, lon, alt, row.log_time));
        }
        if let Some(flag_ll) = tel["flag"].as_array() {
            if let (Some(lat), Some(lon)) = (
                flag_ll.first().and_then(Value::as_f64),
                flag_ll.get(1).and_then(Value::as_f64),
            ) {
                flag = Some((lat, lon));
            }
        }
        // The pickup: where the controller sent its first arm command.
        if pickup.is_none() && row.output.as_ref().is_some_and(|o| !o["arm"].is_null()) {
            if let Some((lat, lon)) = pos.or(last_pos) {
                pickup = Some((lat, lon, ele, row.log_time));
            }
        }
        let Some((lat, lon)) = pos else { continue };
        last_pos = pos;
        // Outside every abstract behaviour (before the first, after the
        // end) the rover stands: no segment of its own.
        if behavior.is_none() {
            continue;
        }
        let new_segment = current_behavior != Some(behavior);
        if new_segment {
            segments.push(Vec::new());
            current_behavior = Some(behavior);
        }
        if new_segment || last_t.is_none_or(|lt| t - lt >= 1.0 - 1e-9) {
            last_t = Some(t);
            if let Some(seg) = segments.last_mut() {
                seg.push(TrackPoint {
                    lat,
                    lon,
                    ele,
                    log_time: row.log_time,
                    behavior,
                });
            }
        }
    }
    let mut waypoints = Vec::new();
    if let Some((lat, lon, ele, time)) = cansat {
        waypoints.push(Waypoint {
            name: "CanSat estimate",
            lat,
            lon,
            ele,
            log_time: Some(time),
        });
    }
    if let Some((lat, lon, ele, time)) = pickup {
        waypoints.push(Waypoint {
            name: "Pickup",
            lat,
            lon,
            ele,
            log_time: Some(time),
        });
    }
    if let Some((lat, lon)) = flag {
        waypoints.push(Waypoint {
            name: "Flag",
            lat,
            lon,
            ele: ground,
            log_time: None,
        });
    }
    (segments, waypoints)
}

fn behavior_name(b: Option<u8>) -> String {
    match b {
        Some(n) => format!("abstract behaviour {n}"),
        None => "no behaviour".into(),
    }
}

fn run_name(record: &RunRecord) -> String {
    record
        .mission
        .as_ref()
        .map_or("Comeback run".into(), |m| m.run_id.clone())
}

/// GPX 1.1: waypoints, then one track with a segment per behaviour.
pub fn gpx(record: &RunRecord) -> String {
    let (segments, waypoints) = track(record);
    let mut out = String::new();
    let _ = writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        out,
        r#"<gpx version="1.1" creator="comeback" xmlns="http://www.topografix.com/GPX/1/1">"#
    );
    let _ = writeln!(
        out,
        "  <metadata><name>{}</name></metadata>",
        xml_escape(&run_name(record))
    );
    for w in &waypoints {
        let _ = write!(
            out,
            r#"  <wpt lat="{:.8}" lon="{:.8}"><ele>{:.2}</ele>"#,
            w.lat, w.lon, w.ele
        );
        if let Some(t) = w.log_time {
            let _ = write!(out, "<time>{}</time>", iso(t));
        }
        let _ = writeln!(out, "<name>{}</name></wpt>", xml_escape(w.name));
    }
    let _ = writeln!(
        out,
        "  <trk><name>{} (estimate)</name>",
        xml_escape(&run_name(record))
    );
    for seg in segments.iter().filter(|s| !s.is_empty()) {
        let _ = writeln!(
            out,
            "    <trkseg><extensions><behavior>{}</behavior></extensions>",
            xml_escape(&behavior_name(seg[0].behavior))
        );
        for p in seg {
            let _ = writeln!(
                out,
                r#"      <trkpt lat="{:.8}" lon="{:.8}"><ele>{:.2}</ele><time>{}</time></trkpt>"#,
                p.lat,
                p.lon,
                p.ele,
                iso(p.log_time)
            );
        }
        let _ = writeln!(out, "    </trkseg>");
    }
    let _ = writeln!(out, "  </trk>\n</gpx>");
    out
}

/// KML 2.2: the waypoints and one line per behaviour segment.
pub fn kml(record: &RunRecord) -> String {
    let (segments, waypoints) = track(record);
    let mut out = String::new();
    let _ = writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(out, r#"<kml xmlns="http://www.opengis.net/kml/2.2">"#);
    let _ = writeln!(
        out,
        "<Document><name>{}</name>",
        xml_escape(&run_name(record))
    );
    for w in &waypoints {
        let _ = writeln!(
            out,
            "  <Placemark><name>{}</name><Point><coordinates>{:.8},{:.8},{:.2}</coordinates></Point></Placemark>",
            xml_escape(w.name),
            w.lon,
            w.lat,
            w.ele
        );
    }
    for seg in segments.iter().filter(|s| s.len() >= 2) {
        let coords: Vec<String> = seg
            .iter()
            .map(|p| format!("{:.8},{:.8},{:.2}", p.lon, p.lat, p.ele))
            .collect();
        let _ = writeln!(
            out,
            "  <Placemark><name>{}</name><TimeSpan><begin>{}</begin><end>{}</end></TimeSpan><LineString><tessellate>1</tessellate><altitudeMode>clampToGround</altitudeMode><coordinates>{}</coordinates></LineString></Placemark>",
            xml_escape(&behavior_name(seg[0].behavior)),
            iso(seg[0].log_time),
            iso(seg[seg.len() - 1].log_time),
            coords.join(" ")
        );
    }
    let _ = writeln!(out, "</Document>\n</kml>");
    out
}

/// The CSV's columns, in order (docs/runs.md says what each holds).
pub const CSV_COLUMNS: [&str; 28] = [
    "tick",
    "t_s",
    "time_utc",
    "mission_state",
    "active_behavior",
    "lat",
    "lon",
    "easting_m",
    "northing_m",
    "bearing_deg",
    "speed_mps",
    "gps_lat",
    "gps_lon",
    "gps_alt_m",
    "gps_valid",
    "compass_deg",
    "beacon_state",
    "beacon_lat",
    "beacon_lon",
    "cmd_speed",
    "cmd_turn",
    "fused_magnitude",
    "fused_direction_deg",
    "to_cansat_m",
    "to_flag_m",
    "estop",
    "truth_lat",
    "truth_lon",
];

fn cell(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::String(s) => {
            if s.contains([',', '"', '\n']) {
                format!("\"{}\"", s.replace('"', "\"\""))
            } else {
                s.clone()
            }
        }
        other => other.to_string(),
    }
}

/// One row per recorded tick, `CSV_COLUMNS` as the header.
pub fn csv(record: &RunRecord) -> String {
    let mut out = CSV_COLUMNS.join(",");
    out.push('\n');
    for (i, row) in rows(record).iter().enumerate() {
        let tel = &row.telemetry;
        let null = Value::Null;
        let input = row.input.as_ref().unwrap_or(&null);
        let gps = &input["sensors"]["gps"];
        let truth = &tel["sim"]["rover"];
        let tick = input.get("tick").cloned().unwrap_or(Value::from(i));
        let cells = [
            tick,
            tel["t"].clone(),
            Value::from(iso(row.log_time)),
            tel["mission_state"].clone(),
            tel["active_behavior"].clone(),
            tel["rover"]["lat"].clone(),
            tel["rover"]["lon"].clone(),
            tel["rover"]["easting"].clone(),
            tel["rover"]["northing"].clone(),
            tel["rover"]["bearing_deg"].clone(),
            tel["rover"]["speed_mps"].clone(),
            gps["value"]["position"]["lat"].clone(),
            gps["value"]["position"]["lon"].clone(),
            gps["value"]["alt_m"].clone(),
            gps["valid"].clone(),
            input["sensors"]["compass"]["value"]["bearing_deg"].clone(),
            tel["beacon"]["state"].clone(),
            tel["beacon"]["lat"].clone(),
            tel["beacon"]["lon"].clone(),
            tel["actuator"]["speed"].clone(),
            tel["actuator"]["turn"].clone(),
            tel["fused"]["magnitude"].clone(),
            tel["fused"]["direction_deg"].clone(),
            tel["distances"]["to_cansat_m"].clone(),
            tel["distances"]["to_flag_m"].clone(),
            tel["estop"].clone(),
            truth.get(0).cloned().unwrap_or(Value::Null),
            truth.get(1).cloned().unwrap_or(Value::Null),
        ];
        let line: Vec<String> = cells.iter().map(cell).collect();
        out.push_str(&line.join(","));
        out.push('\n');
    }
    out
}

/// Telemetry between mission seconds `from` and `to`, every `every`-th
/// tick, at most `limit` snapshots (the API's cost limit).
pub fn telemetry_window(
    record: &RunRecord,
    from: f64,
    to: f64,
    every: usize,
    limit: usize,
) -> Vec<Value> {
    record
        .json(topics::TELEMETRY)
        .map(|(_, v)| v)
        .filter(|v| f(&v["t"]).is_some_and(|t| t >= from && t <= to))
        .step_by(every.max(1))
        .take(limit)
        .collect()
}
