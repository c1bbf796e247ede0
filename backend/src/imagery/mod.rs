//! Offline imagery the team brings: files uploaded into the imagery folder
//! (or put in the maps folder) and the simulator's own picture, listed and served to the
//! console and the Map Tool, which draw them under the zones.
//!
//! - GeoTIFF (`.tif`, `.tiff`; geotiff.rs),
//! - PNG or JPEG with a world file (worldfile.rs),
//! - MBTiles (`.mbtiles`; mbtiles.rs): served tile by tile.
//!
//! A single image is re-projected once into a lat/lon-aligned PNG
//! (georef.rs) and kept, keyed by the file's size and modification time, so
//! a re-dropped file is read again. Everything here is blocking file and
//! pixel work: the API calls it on the map-work pool.

pub mod georef;
pub mod geotiff;
pub mod mbtiles;
pub mod worldfile;

use georef::{LatLonBounds, Raster};
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::SystemTime;

/// Largest file accepted by upload, bytes.
pub const MAX_UPLOAD: usize = 64 << 20;
/// Largest image file read from the folder (MBTiles are read tile by tile).
pub const MAX_IMAGE_FILE: u64 = 256 << 20;

/// What the list says about one imagery file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Entry {
    /// The file name: the imagery's name in the API.
    pub name: String,
    /// "geotiff", "image+world" or "mbtiles".
    pub kind: &'static str,
    /// Lat/lon box the image covers (null for tiles without bounds).
    pub bounds: Option<LatLonBounds>,
    /// Served image size (re-projected), pixels.
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub tiles: Option<mbtiles::TilesetInfo>,
    /// Why the file cannot be shown (it is still listed, so the team knows).
    pub error: Option<String>,
}

#[derive(Debug)]
struct Loaded {
    entry: Entry,
    png: Option<Arc<Vec<u8>>>,
}

type Stamp = (u64, Option<SystemTime>);

/// The imagery in a few folders; the first folder is where uploads go.
#[derive(Debug)]
pub struct Catalog {
    dirs: Vec<PathBuf>,
    cache: Mutex<HashMap<PathBuf, (Stamp, Arc<Loaded>)>>,
}

/// Lookup failures, for the API's status codes.
#[derive(Debug, PartialEq)]
pub enum Problem {
    NotFound(String),
    Unusable(String),
    Bad(String),
    Exists(String),
    Io(String),
}

const IMAGE_EXTS: [&str; 4] = ["tif", "tiff", "png", "jpg"];
/// Files an upload may write: images, their world and projection files, tiles.
const UPLOAD_EXTS: [&str; 12] = [
    "tif", "tiff", "png", "jpg", "jpeg", "pgw", "pngw", "jgw", "jpgw", "wld", "prj", "mbtiles",
];

fn ext_of(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

fn is_imagery(path: &Path) -> bool {
    let ext = ext_of(path);
    IMAGE_EXTS.contains(&ext.as_str()) || ext == "jpeg" || ext == "mbtiles"
}

/// A file name the API accepts: letters, digits, `_-.`, a known extension.
pub fn check_file_name(name: &str) -> Result<(), Problem> {
    let ok = !name.is_empty()
        && name.len() <= 100
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    let ext = ext_of(Path::new(name));
    if !ok || !UPLOAD_EXTS.contains(&ext.as_str()) {
        return Err(Problem::Bad(format!(
            "imagery file name {name:?}: letters, digits, _ - . and one of .{} (at most 100 characters)",
            UPLOAD_EXTS.join(", .")
        )));
    }
    Ok(())
}

fn stamp(path: &Path) -> Option<Stamp> {
    let m = std::fs::metadata(path).ok()?;
    Some((m.len(), m.modified().ok()))
}

fn encode_png(r: &Raster) -> Result<Vec<u8>, String> {
    use image::ImageEncoder as _;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&r.rgba, r.width, r.height, image::ExtendedColorType::Rgba8)
        .map_err(|e| format!("encoding PNG: {e}"))?;
    Ok(out)
}

/// Reads one image file with its georeferencing, re-projected.
pub fn load_image(path: &Path) -> Result<(Raster, LatLonBounds, &'static str), String> {
    let file = path.display().to_string();
    let size = std::fs::metadata(path)
        .map_err(|e| format!("{file}: {e}"))?
        .len();
    if size > MAX_IMAGE_FILE {
        return Err(format!("{file}: {size} bytes, more than {MAX_IMAGE_FILE}"));
    }
    let bytes = std::fs::read(path).map_err(|e| format!("{file}: {e}"))?;
    let (raster, georef, kind) = match ext_of(path).as_str() {
        "tif" | "tiff" => {
            let (r, g) = geotiff::read(&bytes).map_err(|e| format!("{file}: {e}"))?;
            (r, g, "geotiff")
        }
        _ => {
            let world = worldfile::candidates(path)
                .into_iter()
                .find(|p| p.is_file())
                .ok_or_else(|| format!("{file}: no world file beside it (.pgw / .jgw / .wld)"))?;
            let world_name = world.display().to_string();
            let text = std::fs::read_to_string(&world).map_err(|e| format!("{world_name}: {e}"))?;
            let prj = std::fs::read_to_string(path.with_extension("prj")).ok();
            let georef = worldfile::parse(&text, prj.as_deref(), &world_name)?;
            let img = image::load_from_memory(&bytes).map_err(|e| format!("{file}: {e}"))?;
            if img.width() > geotiff::MAX_SIDE || img.height() > geotiff::MAX_SIDE {
                return Err(format!(
                    "{file}: {} x {} pixels, more than {} a side",
                    img.width(),
                    img.height(),
                    geotiff::MAX_SIDE
                ));
            }
            let rgba = img.to_rgba8();
            let r = Raster {
                width: rgba.width(),
                height: rgba.height(),
                rgba: rgba.into_raw(),
            };
            (r, georef, "image+world")
        }
    };
    let (out, bounds) = georef::reproject(&raster, &georef).map_err(|e| format!("{file}: {e}"))?;
    Ok((out, bounds, kind))
}

fn load(path: &Path, name: &str) -> Loaded {
    let entry = |kind, bounds, size: Option<(u32, u32)>, tiles, error| Entry {
        name: name.to_string(),
        kind,
        bounds,
        width: size.map(|s| s.0),
        height: size.map(|s| s.1),
        tiles,
        error,
    };
    if ext_of(path) == "mbtiles" {
        return match mbtiles::info(path) {
            Ok(info) => {
                let bounds = info.bounds.map(|[w, s, e, n]| LatLonBounds {
                    south: s,
                    west: w,
                    north: n,
                    east: e,
                });
                Loaded {
                    entry: entry("mbtiles", bounds, None, Some(info), None),
                    png: None,
                }
            }
            Err(e) => Loaded {
                entry: entry("mbtiles", None, None, None, Some(e)),
                png: None,
            },
        };
    }
    let kind = if matches!(ext_of(path).as_str(), "tif" | "tiff") {
        "geotiff"
    } else {
        "image+world"
    };
    match load_image(path).and_then(|(r, b, k)| encode_png(&r).map(|png| (r, b, k, png))) {
        Ok((r, b, k, png)) => Loaded {
            entry: entry(k, Some(b), Some((r.width, r.height)), None, None),
            png: Some(Arc::new(png)),
        },
        Err(e) => Loaded {
            entry: entry(kind, None, None, None, Some(e)),
            png: None,
        },
    }
}

impl Catalog {
    pub fn new(dirs: Vec<PathBuf>) -> Self {
        Self {
            dirs,
            cache: Mutex::new(HashMap::new()),
        }
    }

    /// Where uploads go.
    pub fn upload_dir(&self) -> Option<&Path> {
        self.dirs.first().map(PathBuf::as_path)
    }

    /// Every imagery file (first folder wins a name), sorted by name.
    fn files(&self) -> Vec<(String, PathBuf)> {
        let mut seen: HashMap<String, PathBuf> = HashMap::new();
        for dir in &self.dirs {
            let Ok(rd) = std::fs::read_dir(dir) else {
                continue;
            };
            for e in rd.flatten() {
                let path = e.path();
                let Some(name) = path.file_name().and_then(|n| n.to_str()).map(String::from) else {
                    continue;
                };
                if path.is_file() && is_imagery(&path) && !name.starts_with('.') {
                    seen.entry(name).or_insert(path);
                }
            }
        }
        let mut out: Vec<_> = seen.into_iter().collect();
        out.sort();
        out
    }

    fn get(&self, name: &str, path: &Path) -> Arc<Loaded> {
        let now = stamp(path);
        if let Some((s, l)) = self.cache.lock().ok().and_then(|c| c.get(path).cloned()) {
            if Some(s) == now {
                return l;
            }
        }
        let loaded = Arc::new(load(path, name));
        if let (Some(s), Ok(mut c)) = (now, self.cache.lock()) {
            c.insert(path.to_path_buf(), (s, loaded.clone()));
        }
        loaded
    }

    /// The list, loading what is new or changed.
    pub fn list(&self) -> Vec<Entry> {
        self.files()
            .into_iter()
            .map(|(name, path)| self.get(&name, &path).entry.clone())
            .collect()
    }

    fn find(&self, name: &str) -> Result<(String, PathBuf), Problem> {
        check_file_name(name)?;
        self.files()
            .into_iter()
            .find(|(n, _)| n == name)
            .ok_or_else(|| Problem::NotFound(format!("no imagery {name:?}")))
    }

    /// A single image's re-projected PNG.
    pub fn image_png(&self, name: &str) -> Result<Arc<Vec<u8>>, Problem> {
        let (name, path) = self.find(name)?;
        let l = self.get(&name, &path);
        match (&l.png, &l.entry.error) {
            (Some(png), _) => Ok(png.clone()),
            (None, Some(e)) => Err(Problem::Unusable(e.clone())),
            (None, None) => Err(Problem::Bad(format!(
                "{name} is a tile set: ask for its tiles"
            ))),
        }
    }

    /// One tile of an MBTiles file, with its format.
    pub fn tile(&self, name: &str, z: u8, x: u32, y: u32) -> Result<(Vec<u8>, String), Problem> {
        let (name, path) = self.find(name)?;
        let l = self.get(&name, &path);
        let info = l
            .entry
            .tiles
            .clone()
            .ok_or_else(|| Problem::Bad(format!("{name} is not a tile set")))?;
        match mbtiles::tile(&path, z, x, y).map_err(Problem::Bad)? {
            Some(t) => Ok((t, info.format)),
            None => Err(Problem::NotFound(format!("{name} has no tile {z}/{x}/{y}"))),
        }
    }

    /// Writes an uploaded file into the upload folder (temporary file, then
    /// rename) and returns its list entry when it is imagery itself.
    pub fn store(
        &self,
        name: &str,
        bytes: &[u8],
        overwrite: bool,
    ) -> Result<Option<Entry>, Problem> {
        check_file_name(name)?;
        let dir = self
            .upload_dir()
            .ok_or_else(|| Problem::Io("no imagery folder".into()))?;
        let path = dir.join(name);
        if path.exists() && !overwrite {
            return Err(Problem::Exists(format!(
                "{name} exists; PUT with ?overwrite=true to replace it"
            )));
        }
        std::fs::create_dir_all(dir).map_err(|e| Problem::Io(format!("{}: {e}", dir.display())))?;
        let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
        std::fs::write(&tmp, bytes)
            .and_then(|()| std::fs::rename(&tmp, &path))
            .map_err(|e| Problem::Io(format!("writing {}: {e}", path.display())))?;
        Ok(is_imagery(&path).then(|| self.get(name, &path).entry.clone()))
    }
}

/// The simulator's top-down picture of its world, as a GeoTIFF in `dir`
/// named after the scenario. Returns the file written.
pub fn write_sim_picture(
    scenario: &rover::sim::Scenario,
    map: &rover::planner::Map,
    dir: &Path,
) -> Result<PathBuf, String> {
    let img = rover::sim::topdown::render(scenario, map, scenario.seed);
    let bytes = geotiff::write_rgb(
        img.width,
        img.height,
        &img.rgb,
        georef::Crs::Utm(img.zone),
        (img.north_west.x, img.north_west.y),
        (img.pixel_m, img.pixel_m),
    )?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join(format!("{}_sim.tif", scenario.name));
    let tmp = dir.join(format!(
        ".{}_sim.tif.tmp-{}",
        scenario.name,
        std::process::id()
    ));
    std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, &path))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

#[cfg(test)]
mod tests;
