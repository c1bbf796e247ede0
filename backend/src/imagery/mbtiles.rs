//! MBTiles: map tiles a team cached at home, in one SQLite file (rusqlite
//! with SQLite built in). Read-only: the metadata (name, format, bounds,
//! zoom range) and one tile at a time. MBTiles rows count from the south
//! (TMS); the browser asks in XYZ (rows from the north): flipped here.

use rusqlite::{Connection, OpenFlags, OptionalExtension};
use serde::Serialize;
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TilesetInfo {
    /// "png", "jpg" or "webp".
    pub format: String,
    /// [west, south, east, north], degrees.
    pub bounds: Option<[f64; 4]>,
    pub minzoom: u8,
    pub maxzoom: u8,
}

fn open(path: &Path) -> Result<Connection, String> {
    Connection::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(|e| format!("{}: not an MBTiles file: {e}", path.display()))
}

/// Reads the metadata; the zoom range falls back to the tiles present.
pub fn info(path: &Path) -> Result<TilesetInfo, String> {
    let db = open(path)?;
    let meta = |key: &str| -> Result<Option<String>, String> {
        db.query_row("SELECT value FROM metadata WHERE name = ?1", [key], |r| {
            r.get::<_, String>(0)
        })
        .optional()
        .map_err(|e| format!("{}: metadata: {e}", path.display()))
    };
    let format = meta("format")?
        .unwrap_or_else(|| "png".into())
        .to_ascii_lowercase();
    if !matches!(format.as_str(), "png" | "jpg" | "jpeg" | "webp") {
        return Err(format!(
            "{}: tile format {format:?}: raster tiles (png, jpg, webp) only",
            path.display()
        ));
    }
    let bounds = match meta("bounds")? {
        Some(text) => {
            let v: Vec<f64> = text
                .split(',')
                .filter_map(|s| s.trim().parse().ok())
                .collect();
            if v.len() != 4 || v[0] >= v[2] || v[1] >= v[3] || v.iter().any(|x| !x.is_finite()) {
                return Err(format!(
                    "{}: metadata bounds {text:?}: expected west,south,east,north",
                    path.display()
                ));
            }
            Some([v[0], v[1], v[2], v[3]])
        }
        None => None,
    };
    let (lo, hi): (Option<i64>, Option<i64>) = db
        .query_row(
            "SELECT MIN(zoom_level), MAX(zoom_level) FROM tiles",
            [],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .map_err(|e| format!("{}: tiles table: {e}", path.display()))?;
    let zoom = |key: &str, fallback: Option<i64>| -> Result<u8, String> {
        let v = meta(key)?
            .and_then(|s| s.trim().parse::<i64>().ok())
            .or(fallback)
            .unwrap_or(0);
        u8::try_from(v.clamp(0, 24)).map_err(|e| e.to_string())
    };
    Ok(TilesetInfo {
        format: if format == "jpeg" {
            "jpg".into()
        } else {
            format
        },
        bounds,
        minzoom: zoom("minzoom", lo)?,
        maxzoom: zoom("maxzoom", hi)?,
    })
}

/// The tile at XYZ (z, x, y), if the file has it.
pub fn tile(path: &Path, z: u8, x: u32, y: u32) -> Result<Option<Vec<u8>>, String> {
    if z > 24 || u64::from(x) >= 1u64 << z || u64::from(y) >= 1u64 << z {
        return Err(format!("tile {z}/{x}/{y} does not exist at zoom {z}"));
    }
    let row = (1u64 << z) - 1 - u64::from(y);
    let db = open(path)?;
    db.query_row(
        "SELECT tile_data FROM tiles WHERE zoom_level = ?1 AND tile_column = ?2 AND tile_row = ?3",
        rusqlite::params![i64::from(z), i64::from(x), row as i64],
        |r| r.get::<_, Vec<u8>>(0),
    )
    .optional()
    .map_err(|e| format!("{}: tile {z}/{x}/{y}: {e}", path.display()))
}
