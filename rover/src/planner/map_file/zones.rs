//! No-go zones as a map file keeps them: polygons, circles and lines with
//! a safety margin, read from and written as GeoJSON (the Map Tool's form),
//! each checked and named when wrong.

use crate::geo::LatLon;
use serde_json::{json, Value};

/// The geometry of a no-go zone, lat/lon.
#[derive(Debug, Clone, PartialEq)]
pub enum ZoneShape {
    /// Outer ring first, then holes; rings need not repeat their first point.
    Polygon {
        rings: Vec<Vec<LatLon>>,
    },
    /// A polyline of the given full width.
    Line {
        points: Vec<LatLon>,
        width_m: f64,
    },
    Circle {
        center: LatLon,
        radius_m: f64,
    },
}

/// A no-go zone: the area the rover must not enter, grown by `margin_m`.
#[derive(Debug, Clone, PartialEq)]
pub struct Zone {
    pub name: String,
    pub margin_m: f64,
    pub shape: ZoneShape,
}

impl Zone {
    pub fn kind(&self) -> &'static str {
        match self.shape {
            ZoneShape::Polygon { .. } => "polygon",
            ZoneShape::Line { .. } => "line",
            ZoneShape::Circle { .. } => "circle",
        }
    }

    /// The zone as a GeoJSON Feature (coordinates `[lon, lat]`).
    pub fn to_feature(&self) -> Value {
        let ll = |p: &LatLon| json!([p.lon, p.lat]);
        let mut props = json!({
            "name": self.name,
            "kind": self.kind(),
            "margin_m": self.margin_m,
        });
        let geometry = match &self.shape {
            ZoneShape::Polygon { rings } => {
                // GeoJSON rings are closed: repeat the first point.
                let rings: Vec<Value> = rings
                    .iter()
                    .map(|r| {
                        let mut v: Vec<Value> = r.iter().map(ll).collect();
                        if let (Some(f), Some(l)) = (r.first(), r.last()) {
                            if f != l {
                                v.push(ll(f));
                            }
                        }
                        Value::Array(v)
                    })
                    .collect();
                json!({"type": "Polygon", "coordinates": rings})
            }
            ZoneShape::Line { points, width_m } => {
                props["width_m"] = json!(width_m);
                json!({"type": "LineString", "coordinates": points.iter().map(ll).collect::<Vec<_>>()})
            }
            ZoneShape::Circle { center, radius_m } => {
                props["radius_m"] = json!(radius_m);
                json!({"type": "Point", "coordinates": ll(center)})
            }
        };
        json!({"type": "Feature", "properties": props, "geometry": geometry})
    }

    /// Reads and checks one GeoJSON Feature; `at` is its field path for errors.
    pub fn from_feature(f: &Value, at: &str) -> Result<Zone, (String, String)> {
        let bad = |field: &str, msg: String| (format!("{at}.{field}"), msg);
        let obj = f.as_object().ok_or_else(|| {
            (
                at.to_string(),
                "must be a GeoJSON Feature object".to_string(),
            )
        })?;
        if obj.get("type").and_then(Value::as_str) != Some("Feature") {
            return Err(bad("type", "must be \"Feature\"".into()));
        }
        let props = obj
            .get("properties")
            .and_then(Value::as_object)
            .ok_or_else(|| bad("properties", "missing or not an object".into()))?;
        let name = props
            .get("name")
            .and_then(Value::as_str)
            .ok_or_else(|| bad("properties.name", "missing or not a string".into()))?
            .to_string();
        let kind = props
            .get("kind")
            .and_then(Value::as_str)
            .ok_or_else(|| bad("properties.kind", "missing or not a string".into()))?;
        let metres = |key: &str, positive: bool| -> Result<f64, (String, String)> {
            let v = props.get(key).and_then(Value::as_f64).ok_or_else(|| {
                bad(
                    &format!("properties.{key}"),
                    "missing or not a number".into(),
                )
            })?;
            let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 } && v <= 100_000.0;
            if !ok {
                let want = if positive { "> 0" } else { ">= 0" };
                return Err(bad(
                    &format!("properties.{key}"),
                    format!("{v} m is not {want} and at most 100 km"),
                ));
            }
            Ok(v)
        };
        let margin_m = metres("margin_m", false)?;
        let geom = obj
            .get("geometry")
            .and_then(Value::as_object)
            .ok_or_else(|| bad("geometry", "missing or not an object".into()))?;
        let gtype = geom.get("type").and_then(Value::as_str).unwrap_or("");
        let coords = geom
            .get("coordinates")
            .ok_or_else(|| bad("geometry.coordinates", "missing".into()))?;
        let position = |v: &Value, field: &str| -> Result<LatLon, (String, String)> {
            let a = v.as_array().filter(|a| a.len() >= 2);
            let (lon, lat) = match a.map(|a| (a[0].as_f64(), a[1].as_f64())) {
                Some((Some(lon), Some(lat))) => (lon, lat),
                _ => return Err(bad(field, "a position must be [lon, lat] numbers".into())),
            };
            let p = LatLon::new(lat, lon);
            p.validate().map_err(|e| bad(field, e.to_string()))?;
            Ok(p)
        };
        let positions =
            |v: &Value, field: &str, min: usize| -> Result<Vec<LatLon>, (String, String)> {
                let arr = v
                    .as_array()
                    .ok_or_else(|| bad(field, "must be an array of positions".into()))?;
                let pts = arr
                    .iter()
                    .enumerate()
                    .map(|(i, p)| position(p, &format!("{field}[{i}]")))
                    .collect::<Result<Vec<_>, _>>()?;
                if pts.len() < min {
                    return Err(bad(
                        field,
                        format!("needs at least {min} positions, has {}", pts.len()),
                    ));
                }
                Ok(pts)
            };
        let want = |t: &str| -> Result<(), (String, String)> {
            if gtype == t {
                Ok(())
            } else {
                Err(bad(
                    "geometry.type",
                    format!("kind {kind:?} needs a {t} geometry, got {gtype:?}"),
                ))
            }
        };
        let shape = match kind {
            "polygon" => {
                want("Polygon")?;
                let rings = coords.as_array().filter(|r| !r.is_empty()).ok_or_else(|| {
                    bad(
                        "geometry.coordinates",
                        "must be a non-empty array of rings".into(),
                    )
                })?;
                let mut out = Vec::new();
                for (i, r) in rings.iter().enumerate() {
                    let mut pts = positions(r, &format!("geometry.coordinates[{i}]"), 3)?;
                    if pts.len() > 3 && pts.first() == pts.last() {
                        pts.pop();
                    }
                    out.push(pts);
                }
                ZoneShape::Polygon { rings: out }
            }
            "line" => {
                want("LineString")?;
                ZoneShape::Line {
                    points: positions(coords, "geometry.coordinates", 2)?,
                    width_m: metres("width_m", true)?,
                }
            }
            "circle" => {
                want("Point")?;
                ZoneShape::Circle {
                    center: position(coords, "geometry.coordinates")?,
                    radius_m: metres("radius_m", true)?,
                }
            }
            other => {
                return Err(bad(
                    "properties.kind",
                    format!("{other:?} is not one of polygon, line, circle"),
                ))
            }
        };
        Ok(Zone {
            name,
            margin_m,
            shape,
        })
    }
}

/// Zones as a GeoJSON FeatureCollection.
pub fn zones_to_geojson(zones: &[Zone]) -> Value {
    json!({
        "type": "FeatureCollection",
        "features": zones.iter().map(Zone::to_feature).collect::<Vec<_>>(),
    })
}

/// Reads a FeatureCollection of zones; errors carry the field path.
pub fn zones_from_geojson(v: &Value) -> Result<Vec<Zone>, (String, String)> {
    let obj = v.as_object().ok_or_else(|| {
        (
            "zones".to_string(),
            "must be a GeoJSON FeatureCollection".to_string(),
        )
    })?;
    if obj.get("type").and_then(Value::as_str) != Some("FeatureCollection") {
        return Err(("zones.type".into(), "must be \"FeatureCollection\"".into()));
    }
    let features = obj
        .get("features")
        .and_then(Value::as_array)
        .ok_or_else(|| {
            (
                "zones.features".to_string(),
                "missing or not an array".to_string(),
            )
        })?;
    features
        .iter()
        .enumerate()
        .map(|(i, f)| Zone::from_feature(f, &format!("zones.features[{i}]")))
        .collect()
}
