//! Mission map files, format v1 (JSON; see `maps/README.md`): the blocked
//! cell grid the planner searches, the UTM frame it lives in, and the no-go
//! zones it was rasterised from (GeoJSON, so the Map Tool can redraw them).
//!
//! [`MapFile`] is the file as written; [`Map`] is a checked, ready-to-plan
//! map. Loading validates everything and names what is wrong and where (file
//! and field), because a bad map found in the field is found too late.

mod zones;

pub use zones::*;

use crate::geo::{LatLon, Point, UtmZone};
use crate::planner::grid::{Cell, Grid};
use crate::planner::smooth::{for_each_touched_cell, CellPoint};
use base64::Engine as _;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::Path;

/// The only format version this code reads and writes.
pub const FORMAT_VERSION: u32 = 1;
/// Cell size limits (metres): below 1 m GPS noise dominates, above 500 m a
/// cell is bigger than most no-go zones.
pub const CELL_M_RANGE: (f64, f64) = (1.0, 500.0);
/// Most cells a map may have: 4096 × 4096, so 4 km × 4 km at 1 m cells (the
/// finest map a team would draw) fits; `bench_planner` rasterises and plans
/// on such a map well under a second.
pub const MAX_CELLS: u64 = 4096 * 4096;

/// Geographic bounds of a map, degrees (WGS84).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    pub south: f64,
    pub west: f64,
    pub north: f64,
    pub east: f64,
}

impl Bounds {
    pub fn center(&self) -> LatLon {
        LatLon::new(
            (self.south + self.north) / 2.0,
            (self.west + self.east) / 2.0,
        )
    }

    /// South-west, south-east, north-west, north-east.
    pub fn corners(&self) -> [LatLon; 4] {
        [
            LatLon::new(self.south, self.west),
            LatLon::new(self.south, self.east),
            LatLon::new(self.north, self.west),
            LatLon::new(self.north, self.east),
        ]
    }

    pub fn contains(&self, p: LatLon) -> bool {
        (self.south..=self.north).contains(&p.lat) && (self.west..=self.east).contains(&p.lon)
    }

    /// Finite, inside what UTM covers (lat -80..84, lon -180..180), and not inverted.
    pub fn check(&self) -> Result<(), String> {
        let all = [self.south, self.west, self.north, self.east];
        if all.iter().any(|v| !v.is_finite()) {
            return Err("all of south, west, north, east must be finite numbers".into());
        }
        for (name, v) in [("south", self.south), ("north", self.north)] {
            if !(-80.0..=84.0).contains(&v) {
                return Err(format!("{name} {v} is outside latitude -80..84"));
            }
        }
        for (name, v) in [("west", self.west), ("east", self.east)] {
            if !(-180.0..=180.0).contains(&v) {
                return Err(format!("{name} {v} is outside longitude -180..180"));
            }
        }
        if self.south >= self.north {
            return Err(format!(
                "south {} is not below north {}",
                self.south, self.north
            ));
        }
        if self.west >= self.east {
            return Err(format!(
                "west {} is not below east {}",
                self.west, self.east
            ));
        }
        Ok(())
    }
}

/// The UTM rectangle a map's grid covers: the smallest cell-aligned
/// rectangle holding the four corners of `bounds` projected into `zone`.
/// `origin` = (min easting, min northing) of those corners;
/// `width = ceil((max easting − min easting) / cell_m)`, `height` likewise.
pub fn grid_extent(
    zone: UtmZone,
    bounds: &Bounds,
    cell_m: f64,
) -> Result<(Point, f64, f64), String> {
    let mut min = Point::new(f64::INFINITY, f64::INFINITY);
    let mut max = Point::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for c in bounds.corners() {
        let p = zone.to_point(c).map_err(|e| e.to_string())?;
        min = Point::new(min.x.min(p.x), min.y.min(p.y));
        max = Point::new(max.x.max(p.x), max.y.max(p.y));
    }
    let w = ((max.x - min.x) / cell_m).ceil().max(1.0);
    let h = ((max.y - min.y) / cell_m).ceil().max(1.0);
    Ok((min, w, h))
}

/// Easting/northing pair as written in files.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Origin {
    pub easting: f64,
    pub northing: f64,
}

/// A map file exactly as stored (format v1). Field meanings: `maps/README.md`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapFile {
    pub format_version: u32,
    pub name: String,
    pub version: u64,
    pub utm_zone: u8,
    pub utm_letter: String,
    pub bounds: Bounds,
    pub origin: Origin,
    pub cell_m: f64,
    pub width: u32,
    pub height: u32,
    /// Row-major bitset from the SW corner, base64 (standard, padded).
    pub blocked: String,
    /// GeoJSON FeatureCollection of the zones, lat/lon.
    pub zones: Value,
}

/// What is wrong with a map and where.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    #[error("{file}: cannot read: {source}")]
    Read {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}:{line}:{column}: {message}")]
    Json {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{file}: {field}: {message}")]
    Invalid {
        file: String,
        field: String,
        message: String,
    },
}

impl MapError {
    pub(crate) fn invalid(file: &str, field: &str, message: impl Into<String>) -> Self {
        MapError::Invalid {
            file: file.to_string(),
            field: field.to_string(),
            message: message.into(),
        }
    }

    /// The field at fault, when the problem is a value (not syntax or I/O).
    pub fn field(&self) -> Option<&str> {
        match self {
            MapError::Invalid { field, .. } => Some(field),
            _ => None,
        }
    }
}

/// A validated map, ready to plan on. The grid is the authority for
/// planning; `zones` are what it was drawn from (kept for editing and display).
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    pub name: String,
    pub version: u64,
    pub zone: UtmZone,
    pub bounds: Bounds,
    /// UTM easting/northing of the grid's south-west corner.
    pub origin: Point,
    pub cell_m: f64,
    pub grid: Grid,
    pub zones: Vec<Zone>,
}

impl Map {
    /// Reads and validates a map file.
    pub fn load(path: impl AsRef<Path>) -> Result<Map, MapError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| MapError::Read {
            file: file.clone(),
            source,
        })?;
        Map::from_json(&text, &file)
    }

    /// Parses and validates map JSON; `source` names it in errors.
    pub fn from_json(text: &str, source: &str) -> Result<Map, MapError> {
        let file: MapFile = serde_json::from_str(text).map_err(|e| MapError::Json {
            file: source.to_string(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        Map::from_file(file, source)
    }

    /// Validates an already-deserialised file.
    pub fn from_file(f: MapFile, source: &str) -> Result<Map, MapError> {
        let bad = |field: &str, msg: String| MapError::invalid(source, field, msg);
        if f.format_version != FORMAT_VERSION {
            return Err(bad(
                "format_version",
                format!(
                    "unknown format version {} (this program reads {FORMAT_VERSION})",
                    f.format_version
                ),
            ));
        }
        let mut letters = f.utm_letter.chars();
        let letter = match (letters.next(), letters.next()) {
            (Some(c), None) => c,
            _ => {
                return Err(bad(
                    "utm_letter",
                    format!("{:?} is not a single letter", f.utm_letter),
                ))
            }
        };
        let zone = UtmZone {
            number: f.utm_zone,
            letter,
        };
        zone.validate().map_err(|e| {
            bad(
                "utm_zone",
                format!("{e} (zone 1-60, band letter C-X without I and O)"),
            )
        })?;
        f.bounds.check().map_err(|m| bad("bounds", m))?;
        if !(f.cell_m.is_finite() && (CELL_M_RANGE.0..=CELL_M_RANGE.1).contains(&f.cell_m)) {
            return Err(bad(
                "cell_m",
                format!(
                    "{} m is outside {}..{} m",
                    f.cell_m, CELL_M_RANGE.0, CELL_M_RANGE.1
                ),
            ));
        }
        if f.width == 0 || f.height == 0 {
            return Err(bad("width", "width and height must be at least 1".into()));
        }
        let cells = u64::from(f.width) * u64::from(f.height);
        if cells > MAX_CELLS {
            return Err(bad(
                "width",
                format!(
                    "{}×{} = {cells} cells is more than the {MAX_CELLS} allowed",
                    f.width, f.height
                ),
            ));
        }
        let (origin, ew, eh) =
            grid_extent(zone, &f.bounds, f.cell_m).map_err(|m| bad("bounds", m))?;
        for (field, got, want) in [("width", f.width, ew), ("height", f.height, eh)] {
            if (f64::from(got) - want).abs() > 1.0 {
                return Err(bad(
                    field,
                    format!(
                        "{got} cells does not match the bounds: expected {want} (±1) at {} m cells",
                        f.cell_m
                    ),
                ));
            }
        }
        for (field, got, want) in [
            ("origin.easting", f.origin.easting, origin.x),
            ("origin.northing", f.origin.northing, origin.y),
        ] {
            if !got.is_finite() || (got - want).abs() > f.cell_m {
                return Err(bad(
                    field,
                    format!(
                        "{got} is more than one cell from the bounds' south-west corner {want:.3}"
                    ),
                ));
            }
        }
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(f.blocked.as_bytes())
            .map_err(|e| bad("blocked", format!("not standard padded base64: {e}")))?;
        let grid = Grid::from_bytes(f.width, f.height, &bytes)
            .map_err(|e| bad("blocked", e.to_string()))?;
        let zones = zones_from_geojson(&f.zones).map_err(|(field, msg)| bad(&field, msg))?;
        Ok(Map {
            name: f.name,
            version: f.version,
            zone,
            bounds: f.bounds,
            origin: Point::new(f.origin.easting, f.origin.northing),
            cell_m: f.cell_m,
            grid,
            zones,
        })
    }

    /// The map as a file value.
    pub fn to_file(&self) -> MapFile {
        MapFile {
            format_version: FORMAT_VERSION,
            name: self.name.clone(),
            version: self.version,
            utm_zone: self.zone.number,
            utm_letter: self.zone.letter.to_string(),
            bounds: self.bounds,
            origin: Origin {
                easting: self.origin.x,
                northing: self.origin.y,
            },
            cell_m: self.cell_m,
            width: self.grid.width(),
            height: self.grid.height(),
            blocked: base64::engine::general_purpose::STANDARD.encode(self.grid.to_bytes()),
            zones: zones_to_geojson(&self.zones),
        }
    }

    /// Pretty JSON of the map, newline-terminated.
    pub fn to_json(&self) -> String {
        // A MapFile of plain numbers and strings always serialises.
        let mut s = serde_json::to_string_pretty(&self.to_file()).unwrap_or_default();
        s.push('\n');
        s
    }

    /// Bumps `version` (a re-saved map is a new version) and writes the file.
    pub fn save(&mut self, path: impl AsRef<Path>) -> Result<(), MapError> {
        self.version += 1;
        let path = path.as_ref();
        crate::atomic_write::write_atomic(path, self.to_json().as_bytes()).map_err(|source| {
            MapError::Read {
                file: path.display().to_string(),
                source,
            }
        })
    }

    /// UTM point -> continuous cell coordinates (cell (0,0) spans [0,1]²).
    pub fn to_cell_coords(&self, p: Point) -> CellPoint {
        (
            (p.x - self.origin.x) / self.cell_m,
            (p.y - self.origin.y) / self.cell_m,
        )
    }

    /// Continuous cell coordinates -> UTM point.
    pub fn from_cell_coords(&self, c: CellPoint) -> Point {
        Point::new(
            self.origin.x + c.0 * self.cell_m,
            self.origin.y + c.1 * self.cell_m,
        )
    }

    /// The cell holding a UTM point, `None` off the map.
    pub fn cell_of(&self, p: Point) -> Option<Cell> {
        let (x, y) = self.to_cell_coords(p);
        if !(x.is_finite() && y.is_finite()) || x < 0.0 || y < 0.0 {
            return None;
        }
        let c = Cell::new(
            x.floor().min(u32::MAX as f64) as u32,
            y.floor().min(u32::MAX as f64) as u32,
        );
        self.grid.in_bounds(c).then_some(c)
    }

    /// UTM centre of a cell.
    pub fn cell_center(&self, c: Cell) -> Point {
        self.from_cell_coords((f64::from(c.x) + 0.5, f64::from(c.y) + 0.5))
    }

    /// Does the straight segment a–b touch a blocked cell of the map? Exact
    /// closed-square test (a corner or edge touch counts). Parts of the
    /// segment outside the map are not blocked cells and do not count; use
    /// [`Map::cell_of`] to check for leaving the map.
    pub fn segment_crosses_blocked(&self, a: Point, b: Point) -> bool {
        let (ca, cb) = (self.to_cell_coords(a), self.to_cell_coords(b));
        !for_each_touched_cell(ca, cb, |x, y| {
            !(self.grid.in_bounds_i(x, y) && self.grid.is_blocked_i(x, y))
        })
    }

    /// Lat/lon -> this map's UTM frame.
    pub fn to_point(&self, p: LatLon) -> Result<Point, crate::geo::GeoError> {
        self.zone.to_point(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn sample() -> Map {
        let bounds = Bounds {
            south: 39.78,
            west: -119.99,
            north: 39.81,
            east: -119.95,
        };
        let zone = UtmZone::of(bounds.center()).expect("zone");
        let (origin, w, h) = grid_extent(zone, &bounds, 100.0).expect("extent");
        let mut grid = Grid::new(w as u32, h as u32);
        grid.set_blocked(Cell::new(3, 4), true);
        Map {
            name: "sample".into(),
            version: 3,
            zone,
            bounds,
            origin,
            cell_m: 100.0,
            grid,
            zones: vec![
                Zone {
                    name: "fence".into(),
                    margin_m: 5.0,
                    shape: ZoneShape::Line {
                        points: vec![LatLon::new(39.79, -119.98), LatLon::new(39.80, -119.97)],
                        width_m: 10.0,
                    },
                },
                Zone {
                    name: "pond".into(),
                    margin_m: 0.0,
                    shape: ZoneShape::Polygon {
                        rings: vec![vec![
                            LatLon::new(39.79, -119.98),
                            LatLon::new(39.79, -119.97),
                            LatLon::new(39.80, -119.97),
                        ]],
                    },
                },
                Zone {
                    name: "tower".into(),
                    margin_m: 2.0,
                    shape: ZoneShape::Circle {
                        center: LatLon::new(39.795, -119.96),
                        radius_m: 20.0,
                    },
                },
            ],
        }
    }

    fn edit(f: impl FnOnce(&mut Value)) -> Result<Map, MapError> {
        let mut v: Value = serde_json::from_str(&sample().to_json()).expect("json");
        f(&mut v);
        Map::from_json(&v.to_string(), "t.json")
    }

    fn field_of(r: Result<Map, MapError>) -> String {
        match r {
            Err(e) => e.field().unwrap_or("").to_string(),
            Ok(_) => panic!("accepted"),
        }
    }

    #[test]
    fn round_trips_through_json() {
        let m = sample();
        let back = Map::from_json(&m.to_json(), "mem").expect("valid");
        assert_eq!(back, m);
    }

    #[test]
    fn every_kind_of_problem_names_its_field() {
        assert_eq!(
            field_of(edit(|v| v["format_version"] = json!(2))),
            "format_version"
        );
        assert_eq!(field_of(edit(|v| v["utm_zone"] = json!(61))), "utm_zone");
        assert_eq!(
            field_of(edit(|v| v["utm_letter"] = json!("SS"))),
            "utm_letter"
        );
        assert_eq!(
            field_of(edit(|v| v["bounds"]["south"] = json!(40.0))),
            "bounds"
        );
        assert_eq!(
            field_of(edit(|v| v["bounds"]["east"] = json!(190.0))),
            "bounds"
        );
        assert_eq!(field_of(edit(|v| v["cell_m"] = json!(0.5))), "cell_m");
        assert_eq!(field_of(edit(|v| v["cell_m"] = json!(501))), "cell_m");
        assert_eq!(field_of(edit(|v| v["width"] = json!(60))), "width");
        assert_eq!(field_of(edit(|v| v["height"] = json!(1))), "height");
        assert_eq!(field_of(edit(|v| v["width"] = json!(5000))), "width");
        assert_eq!(
            field_of(edit(|v| v["origin"]["easting"] = json!(0.0))),
            "origin.easting"
        );
        assert_eq!(field_of(edit(|v| v["blocked"] = json!("AAAA"))), "blocked");
        assert_eq!(field_of(edit(|v| v["blocked"] = json!("!!"))), "blocked");
        assert_eq!(
            field_of(edit(
                |v| v["zones"]["features"][0]["properties"]["width_m"] = json!(-1)
            )),
            "zones.features[0].properties.width_m"
        );
        assert_eq!(
            field_of(edit(
                |v| v["zones"]["features"][1]["properties"]["kind"] = json!("blob")
            )),
            "zones.features[1].properties.kind"
        );
        assert_eq!(
            field_of(edit(
                |v| v["zones"]["features"][2]["geometry"]["type"] = json!("Polygon")
            )),
            "zones.features[2].geometry.type"
        );
        assert_eq!(
            field_of(edit(
                |v| v["zones"]["features"][1]["geometry"]["coordinates"][0][1] = json!([1])
            )),
            "zones.features[1].geometry.coordinates[0][1]"
        );
        // One cell of rounding tolerance is accepted.
        let w = sample().grid.width();
        assert!(edit(|v| {
            v["width"] = json!(w + 1);
            let g = Grid::new(w + 1, sample().grid.height());
            v["blocked"] = json!(base64::engine::general_purpose::STANDARD.encode(g.to_bytes()));
        })
        .is_ok());
    }

    #[test]
    fn syntax_errors_carry_line_and_column() {
        let text = sample()
            .to_json()
            .replacen("\"cell_m\": 100.0", "\"cell_m\": \"x\"", 1);
        match Map::from_json(&text, "bad.json") {
            Err(MapError::Json { file, line, .. }) => {
                assert_eq!(file, "bad.json");
                assert!(line > 1);
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            edit(|v| v["extra"] = json!(1)),
            Err(MapError::Json { .. })
        ));
    }

    #[test]
    fn cells_and_points_convert_and_segments_see_blocked_cells() {
        let m = sample();
        let c = Cell::new(3, 4);
        assert_eq!(m.cell_of(m.cell_center(c)), Some(c));
        assert_eq!(m.cell_of(Point::new(m.origin.x - 1.0, m.origin.y)), None);
        let left = m.cell_center(Cell::new(1, 4));
        let right = m.cell_center(Cell::new(6, 4));
        assert!(m.segment_crosses_blocked(left, right));
        let above = m.cell_center(Cell::new(1, 5));
        let above_r = m.cell_center(Cell::new(6, 5));
        assert!(!m.segment_crosses_blocked(above, above_r));
        // Touching the blocked cell's corner counts.
        let corner = m.from_cell_coords((3.0, 4.0));
        assert!(m.segment_crosses_blocked(m.from_cell_coords((2.0, 3.0)), corner));
    }
}
