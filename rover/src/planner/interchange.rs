//! No-go zones in and out of other tools' files: GeoJSON (any
//! FeatureCollection; ours carries `name`, `kind`, `margin_m`, `width_m`,
//! `radius_m` and the map's `bounds`) and QGroundControl `.plan` files
//! (their `geoFence`: inclusion fences become the map's boundary, exclusion
//! fences become zones). Written from the published formats.

use super::limits::check_zone_limits;
use super::map_file::{zones_to_geojson, Bounds, Map, Zone, ZoneShape};
use crate::geo::LatLon;
use serde_json::{json, Value};

/// What an imported file held.
#[derive(Debug, Clone, PartialEq)]
pub struct Imported {
    pub zones: Vec<Zone>,
    pub bounds: Option<Bounds>,
    pub warnings: Vec<String>,
}

/// An import must fit in a map: zone count, vertices and names are checked
/// before the Map Tool ever sees the zones.
fn within_limits(out: Imported) -> Result<Imported, String> {
    check_zone_limits(&out.zones).map_err(|e| format!("{}: {}", e.field, e.message))?;
    Ok(out)
}

/// A line drawn elsewhere has no width; this one is assumed (and said).
const DEFAULT_LINE_WIDTH_M: f64 = 10.0;

fn latlon_pair(v: &Value, at: &str, lon_first: bool) -> Result<LatLon, String> {
    let a = v
        .as_array()
        .filter(|a| a.len() >= 2)
        .ok_or_else(|| format!("{at}: expected a coordinate pair"))?;
    let (x, y) = (a[0].as_f64(), a[1].as_f64());
    let (Some(x), Some(y)) = (x, y) else {
        return Err(format!("{at}: coordinates must be numbers"));
    };
    let p = if lon_first {
        LatLon::new(y, x)
    } else {
        LatLon::new(x, y)
    };
    p.validate().map_err(|e| format!("{at}: {e}"))?;
    Ok(p)
}

fn ring(v: &Value, at: &str, lon_first: bool) -> Result<Vec<LatLon>, String> {
    v.as_array()
        .ok_or_else(|| format!("{at}: expected a list of positions"))?
        .iter()
        .enumerate()
        .map(|(i, p)| latlon_pair(p, &format!("{at}[{i}]"), lon_first))
        .collect()
}

/// Reads GeoJSON: a FeatureCollection, a Feature or a bare geometry.
pub fn import_geojson(text: &str) -> Result<Imported, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    let features: Vec<Value> = match v.get("type").and_then(Value::as_str) {
        Some("FeatureCollection") => v
            .get("features")
            .and_then(Value::as_array)
            .cloned()
            .ok_or("FeatureCollection without a features list")?,
        Some("Feature") => vec![v.clone()],
        Some("Polygon" | "MultiPolygon" | "LineString" | "MultiLineString" | "Point") => {
            vec![json!({"type": "Feature", "properties": {}, "geometry": v})]
        }
        Some(other) => return Err(format!("not GeoJSON a Map Tool can use (type {other:?})")),
        None => return Err("not GeoJSON: no \"type\"".into()),
    };
    let mut out = Imported {
        zones: Vec::new(),
        bounds: None,
        warnings: Vec::new(),
    };
    if let Some(b) = v.get("bounds") {
        let f = |k: &str| b.get(k).and_then(Value::as_f64);
        if let (Some(south), Some(west), Some(north), Some(east)) =
            (f("south"), f("west"), f("north"), f("east"))
        {
            out.bounds = Some(Bounds {
                south,
                west,
                north,
                east,
            });
        }
    }
    for (i, f) in features.iter().enumerate() {
        let at = format!("features[{i}]");
        let props = f.get("properties").and_then(Value::as_object);
        if props.is_some_and(|p| p.contains_key("kind")) {
            out.zones
                .push(Zone::from_feature(f, &at).map_err(|(field, m)| format!("{field}: {m}"))?);
            continue;
        }
        let name = props
            .and_then(|p| p.get("name"))
            .and_then(Value::as_str)
            .map_or_else(|| format!("zone {}", out.zones.len() + 1), String::from);
        let margin_m = props
            .and_then(|p| p.get("margin_m"))
            .and_then(Value::as_f64)
            .unwrap_or(0.0);
        let geometry = f
            .get("geometry")
            .ok_or_else(|| format!("{at}: no geometry"))?;
        let coords = geometry
            .get("coordinates")
            .ok_or_else(|| format!("{at}.geometry: no coordinates"))?;
        let mut push = |shape: ZoneShape| {
            out.zones.push(Zone {
                name: name.clone(),
                margin_m,
                shape,
            })
        };
        match geometry.get("type").and_then(Value::as_str) {
            Some("Polygon") => {
                let rings = coords
                    .as_array()
                    .ok_or_else(|| format!("{at}: polygon without rings"))?;
                let rings = rings
                    .iter()
                    .enumerate()
                    .map(|(r, v)| ring(v, &format!("{at}.rings[{r}]"), true))
                    .collect::<Result<_, _>>()?;
                push(ZoneShape::Polygon { rings });
            }
            Some("MultiPolygon") => {
                for (k, poly) in coords.as_array().into_iter().flatten().enumerate() {
                    let rings = poly
                        .as_array()
                        .ok_or_else(|| format!("{at}[{k}]: polygon without rings"))?;
                    let rings = rings
                        .iter()
                        .enumerate()
                        .map(|(r, v)| ring(v, &format!("{at}[{k}].rings[{r}]"), true))
                        .collect::<Result<_, _>>()?;
                    push(ZoneShape::Polygon { rings });
                }
            }
            Some("LineString") => {
                let width_m = props
                    .and_then(|p| p.get("width_m"))
                    .and_then(Value::as_f64)
                    .unwrap_or(DEFAULT_LINE_WIDTH_M);
                push(ZoneShape::Line {
                    points: ring(coords, &at, true)?,
                    width_m,
                });
                out.warnings
                    .push(format!("{at}: a line without width_m: {width_m} m assumed"));
            }
            Some("Point") => {
                let radius = props
                    .and_then(|p| p.get("radius_m").or_else(|| p.get("radius")))
                    .and_then(Value::as_f64);
                let Some(radius_m) = radius else {
                    return Err(format!(
                        "{at}: a point needs a radius_m property to be a circle zone"
                    ));
                };
                push(ZoneShape::Circle {
                    center: latlon_pair(coords, &at, true)?,
                    radius_m,
                });
            }
            other => return Err(format!("{at}: geometry {other:?} cannot be a no-go zone")),
        }
    }
    within_limits(out)
}

/// Reads a QGroundControl `.plan` file's geofence.
pub fn import_plan(text: &str) -> Result<Imported, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    if v.get("fileType").and_then(Value::as_str) != Some("Plan") {
        return Err("not a QGroundControl .plan file (fileType is not \"Plan\")".into());
    }
    let fence = v.get("geoFence").ok_or("the .plan file has no geoFence")?;
    let mut out = Imported {
        zones: Vec::new(),
        bounds: None,
        warnings: Vec::new(),
    };
    let include = |b: Bounds, out: &mut Imported, what: &str| {
        if out.bounds.is_some() {
            out.warnings.push(format!(
                "{what}: only the first inclusion fence becomes the boundary"
            ));
        } else {
            out.bounds = Some(b);
        }
    };
    for (i, p) in fence
        .get("polygons")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .enumerate()
    {
        let at = format!("geoFence.polygons[{i}]");
        let pts = ring(
            p.get("polygon")
                .ok_or_else(|| format!("{at}: no polygon"))?,
            &at,
            false,
        )?;
        if p.get("inclusion").and_then(Value::as_bool).unwrap_or(false) {
            include(bbox(&pts), &mut out, &at);
        } else {
            out.zones.push(Zone {
                name: format!("fence {}", i + 1),
                margin_m: 0.0,
                shape: ZoneShape::Polygon { rings: vec![pts] },
            });
        }
    }
    for (i, c) in fence
        .get("circles")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .enumerate()
    {
        let at = format!("geoFence.circles[{i}]");
        let circle = c.get("circle").ok_or_else(|| format!("{at}: no circle"))?;
        let center = latlon_pair(
            circle
                .get("center")
                .ok_or_else(|| format!("{at}: no center"))?,
            &at,
            false,
        )?;
        let radius_m = circle
            .get("radius")
            .and_then(Value::as_f64)
            .ok_or_else(|| format!("{at}: no radius"))?;
        if c.get("inclusion").and_then(Value::as_bool).unwrap_or(false) {
            let dlat = radius_m / 111_320.0;
            let dlon = dlat / center.lat.to_radians().cos().max(0.01);
            include(
                Bounds {
                    south: center.lat - dlat,
                    west: center.lon - dlon,
                    north: center.lat + dlat,
                    east: center.lon + dlon,
                },
                &mut out,
                &at,
            );
        } else {
            out.zones.push(Zone {
                name: format!("circle {}", i + 1),
                margin_m: 0.0,
                shape: ZoneShape::Circle { center, radius_m },
            });
        }
    }
    if !out.zones.is_empty() {
        out.warnings.push(format!(
            ".plan files carry no zone names or margins: {} zone(s) are named {} with no margin",
            out.zones.len(),
            out.zones
                .iter()
                .map(|z| format!("{:?}", z.name))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    within_limits(out)
}

fn bbox(pts: &[LatLon]) -> Bounds {
    let mut b = Bounds {
        south: f64::MAX,
        west: f64::MAX,
        north: f64::MIN,
        east: f64::MIN,
    };
    for p in pts {
        b.south = b.south.min(p.lat);
        b.north = b.north.max(p.lat);
        b.west = b.west.min(p.lon);
        b.east = b.east.max(p.lon);
    }
    b
}

/// A map's zones as GeoJSON, with its bounds and cell size alongside.
pub fn export_geojson(map: &Map) -> Value {
    let mut v = zones_to_geojson(&map.zones);
    v["bounds"] = json!({"south": map.bounds.south, "west": map.bounds.west, "north": map.bounds.north, "east": map.bounds.east});
    v["cell_m"] = json!(map.cell_m);
    v["name"] = json!(map.name);
    v
}

/// A map as a QGroundControl `.plan` geofence: the bounds as the inclusion
/// polygon, polygon and circle zones as exclusions, and each line leg as an
/// exclusion rectangle of its width plus margin (QGC has no lines).
/// Margins of polygons are not expressible there and are dropped (listed).
pub fn export_plan(map: &Map) -> (Value, Vec<String>) {
    let b = &map.bounds;
    let mut polygons = vec![json!({
        "inclusion": true, "version": 1,
        "polygon": [[b.south, b.west], [b.south, b.east], [b.north, b.east], [b.north, b.west]],
    })];
    let mut circles = Vec::new();
    let mut warnings = Vec::new();
    for z in &map.zones {
        match &z.shape {
            ZoneShape::Polygon { rings } => {
                if rings.len() > 1 {
                    warnings.push(format!(
                        "zone {:?}: holes are not expressible in .plan",
                        z.name
                    ));
                }
                if z.margin_m > 0.0 {
                    warnings.push(format!(
                        "zone {:?}: its {} m margin is dropped",
                        z.name, z.margin_m
                    ));
                }
                let pts: Vec<[f64; 2]> = rings[0].iter().map(|p| [p.lat, p.lon]).collect();
                polygons.push(json!({"inclusion": false, "version": 1, "polygon": pts}));
            }
            ZoneShape::Circle { center, radius_m } => {
                circles.push(json!({"inclusion": false, "version": 1, "circle": {"center": [center.lat, center.lon], "radius": radius_m + z.margin_m}}));
            }
            ZoneShape::Line { points, width_m } => {
                let half = width_m / 2.0 + z.margin_m;
                for w in points.windows(2) {
                    polygons.push(json!({"inclusion": false, "version": 1, "polygon": leg_rectangle(w[0], w[1], half)}));
                }
            }
        }
    }
    let plan = json!({
        "fileType": "Plan", "version": 1, "groundStation": "Comeback",
        "geoFence": {"version": 2, "polygons": polygons, "circles": circles},
        "mission": {"version": 2, "items": [], "plannedHomePosition": [(b.south + b.north) / 2.0, (b.west + b.east) / 2.0, 0.0], "firmwareType": 0, "vehicleType": 10, "cruiseSpeed": 4.5, "hoverSpeed": 0},
        "rallyPoints": {"version": 2, "points": []},
    });
    (plan, warnings)
}

/// Everything of `map` a `.plan` file cannot keep, one sentence each, so the
/// Map Tool can list it before the user accepts the export: zone names
/// (a `.plan` fence has none: they come back as "fence N" / "circle N"),
/// polygon margins and holes, lines (turned into one rectangle per leg,
/// width and margin folded in) and circle margins (folded into the radius).
pub fn plan_losses(map: &Map) -> Vec<String> {
    let mut losses = Vec::new();
    // The names import_plan gives back, in export order.
    let mut polygon_index = 1; // polygons[0] is the inclusion fence
    let mut circle_index = 0;
    for z in &map.zones {
        let back = match &z.shape {
            ZoneShape::Polygon { rings } => {
                if rings.len() > 1 {
                    losses.push(format!(
                        "zone {:?}: its {} hole(s) are dropped (.plan has no holes)",
                        z.name,
                        rings.len() - 1
                    ));
                }
                if z.margin_m > 0.0 {
                    losses.push(format!(
                        "zone {:?}: its {} m margin is dropped (.plan has no margins)",
                        z.name, z.margin_m
                    ));
                }
                polygon_index += 1;
                format!("fence {polygon_index}")
            }
            ZoneShape::Circle { .. } => {
                if z.margin_m > 0.0 {
                    losses.push(format!(
                        "zone {:?}: its {} m margin is folded into the radius",
                        z.name, z.margin_m
                    ));
                }
                circle_index += 1;
                format!("circle {circle_index}")
            }
            ZoneShape::Line { points, width_m } => {
                let legs = points.len().saturating_sub(1);
                losses.push(format!(
                    "zone {:?}: the {width_m} m wide line becomes {legs} rectangle(s) (.plan has no lines){}",
                    z.name,
                    if z.margin_m > 0.0 {
                        format!(", its {} m margin folded in", z.margin_m)
                    } else {
                        String::new()
                    }
                ));
                let first = polygon_index + 1;
                polygon_index += legs;
                format!("fence {first}")
            }
        };
        if z.name != back {
            losses.push(format!(
                "zone {:?}: its name is dropped (.plan has no names; it comes back as {back:?})",
                z.name
            ));
        }
    }
    losses
}

/// The rectangle `half` metres either side of the leg a-b (local flat approximation).
fn leg_rectangle(a: LatLon, b: LatLon, half: f64) -> Vec<[f64; 2]> {
    let m_lat = 111_320.0;
    let m_lon = 111_320.0 * a.lat.to_radians().cos();
    let (dx, dy) = ((b.lon - a.lon) * m_lon, (b.lat - a.lat) * m_lat);
    let len = dx.hypot(dy).max(1e-9);
    let (nx, ny) = (-dy / len * half, dx / len * half);
    let off = |p: LatLon, s: f64| [p.lat + s * ny / m_lat, p.lon + s * nx / m_lon];
    vec![off(a, 1.0), off(b, 1.0), off(b, -1.0), off(a, -1.0)]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn white_lake() -> Map {
        Map::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../maps/white_lake.json"
        ))
        .expect("shipped map")
    }

    #[test]
    fn geojson_round_trips_our_own_export() {
        let map = white_lake();
        let text = export_geojson(&map).to_string();
        let back = import_geojson(&text).expect("imports");
        assert_eq!(back.zones, map.zones);
        assert_eq!(back.bounds, Some(map.bounds));
    }

    #[test]
    fn plain_geojson_from_another_tool_imports_with_defaults() {
        let text = r#"{"type":"FeatureCollection","features":[
            {"type":"Feature","properties":{"name":"pond"},"geometry":{"type":"Polygon","coordinates":[[[-119.97,39.79],[-119.96,39.79],[-119.96,39.80],[-119.97,39.79]]]}},
            {"type":"Feature","properties":{},"geometry":{"type":"LineString","coordinates":[[-119.97,39.79],[-119.96,39.80]]}},
            {"type":"Feature","properties":{"radius":40},"geometry":{"type":"Point","coordinates":[-119.965,39.795]}}]}"#;
        let imp = import_geojson(text).expect("imports");
        assert_eq!(imp.zones.len(), 3);
        assert_eq!(imp.zones[0].name, "pond");
        assert_eq!(imp.zones[1].kind(), "line");
        assert!(
            matches!(imp.zones[2].shape, ZoneShape::Circle { radius_m, .. } if radius_m == 40.0)
        );
        assert_eq!(imp.warnings.len(), 1, "the assumed line width is said");
    }

    #[test]
    fn plan_files_import_fences_and_export_back() {
        let map = white_lake();
        let (plan, warnings) = export_plan(&map);
        assert!(warnings.is_empty(), "{warnings:?}");
        let imp = import_plan(&plan.to_string()).expect("imports");
        let b = imp.bounds.expect("inclusion fence is the boundary");
        assert!(
            (b.south - map.bounds.south).abs() < 1e-9 && (b.east - map.bounds.east).abs() < 1e-9
        );
        // The one 320 m line becomes one exclusion rectangle per leg.
        assert_eq!(imp.zones.len(), 1);
        let ZoneShape::Polygon { rings } = &imp.zones[0].shape else {
            panic!("a polygon")
        };
        assert_eq!(rings[0].len(), 4);
        let text = r#"{"fileType":"Plan","version":1,"geoFence":{"version":2,
            "polygons":[{"inclusion":false,"version":1,"polygon":[[39.79,-119.97],[39.79,-119.96],[39.80,-119.96]]}],
            "circles":[{"inclusion":false,"version":1,"circle":{"center":[39.795,-119.965],"radius":25}},
                       {"inclusion":true,"version":1,"circle":{"center":[39.795,-119.965],"radius":2000}}]}}"#;
        let imp = import_plan(text).expect("imports");
        assert_eq!(imp.zones.len(), 2);
        assert!(imp.bounds.is_some());
    }

    #[test]
    fn plan_losses_name_every_margin_name_and_line_before_export() {
        let mut map = white_lake();
        let before = plan_losses(&map);
        // white_lake's one zone is a line: it becomes rectangles, and its name goes.
        assert!(before.iter().any(|l| l.contains("rectangle")), "{before:?}");
        map.zones.push(Zone {
            name: "zone 1".into(),
            margin_m: 10.0,
            shape: ZoneShape::Polygon {
                rings: vec![vec![
                    LatLon::new(39.79, -119.97),
                    LatLon::new(39.79, -119.968),
                    LatLon::new(39.791, -119.968),
                ]],
            },
        });
        let losses = plan_losses(&map);
        assert!(
            losses
                .iter()
                .any(|l| l.contains("\"zone 1\": its 10 m margin is dropped")),
            "{losses:?}"
        );
        assert!(
            losses
                .iter()
                .any(|l| l.contains("\"zone 1\": its name is dropped")),
            "{losses:?}"
        );
        // What the import gives back is the name the loss list announced.
        let (plan, _) = export_plan(&map);
        let imp = import_plan(&plan.to_string()).expect("imports");
        let last = &imp.zones.last().expect("zones").name;
        assert!(
            losses
                .iter()
                .any(|l| l.contains(&format!("comes back as {last:?}"))),
            "{last} in {losses:?}"
        );
        assert!(imp.zones.iter().all(|z| z.margin_m == 0.0));
        assert!(
            imp.warnings
                .iter()
                .any(|w| w.contains("no zone names or margins")),
            "{:?}",
            imp.warnings
        );
    }

    #[test]
    fn files_that_are_neither_are_refused_plainly() {
        assert!(import_geojson("not json")
            .expect_err("bad")
            .contains("not JSON"));
        assert!(import_geojson(r#"{"type":"Topology"}"#).is_err());
        assert!(import_plan(r#"{"fileType":"Mission"}"#)
            .expect_err("bad")
            .contains(".plan"));
        assert!(import_geojson(r#"{"type":"Point","coordinates":[0,0]}"#)
            .expect_err("no radius")
            .contains("radius"));
        assert!(import_plan(
            r#"{"fileType":"Plan","geoFence":{"polygons":[{"polygon":[[95,0],[1,1],[2,2]]}]}}"#
        )
        .is_err());
    }
}
