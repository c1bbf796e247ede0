//! GeoTIFF in and out, with the `tiff` crate: the image (8-bit grey, RGB or
//! RGBA) and its georeferencing from the GeoTIFF tags: ModelPixelScale
//! (33550) with one ModelTiepoint (33922), or ModelTransformation (34264),
//! and the GeoKeyDirectory (34735) naming the coordinate system, WGS84
//! (EPSG:4326) or UTM on WGS84 (EPSG:326zz north, 327zz south). The
//! raster type PixelIsPoint (the tiepoint is a pixel's centre) is honoured.

use super::georef::{Crs, Georef, Raster};
use rover::geo::UtmZone;
use std::io::Cursor;
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::encoder::{colortype, TiffEncoder};
use tiff::tags::Tag;
use tiff::ColorType;

const MODEL_PIXEL_SCALE: u16 = 33550;
const MODEL_TIEPOINT: u16 = 33922;
const MODEL_TRANSFORMATION: u16 = 34264;
const GEO_KEY_DIRECTORY: u16 = 34735;

const GT_MODEL_TYPE: u16 = 1024;
const GT_RASTER_TYPE: u16 = 1025;
const GEOGRAPHIC_TYPE: u16 = 2048;
const PROJECTED_CS_TYPE: u16 = 3072;
const RASTER_PIXEL_IS_POINT: u16 = 2;

/// Pixels along a side at most (a 16k x 16k RGBA image is 1 GiB).
pub const MAX_SIDE: u32 = 12_000;

fn tag(n: u16) -> Tag {
    Tag::from_u16_exhaustive(n)
}

/// The GeoKeyDirectory's (key, value) pairs that hold their value inline.
fn geo_keys(dir: &[u16]) -> Vec<(u16, u16)> {
    // Header: version, revision, minor revision, number of keys; then
    // (key, location, count, value) per key; location 0 = value inline.
    let n = dir.get(3).copied().unwrap_or(0) as usize;
    (0..n)
        .filter_map(|i| dir.get(4 + i * 4..8 + i * 4))
        .filter(|k| k[1] == 0)
        .map(|k| (k[0], k[3]))
        .collect()
}

fn crs_of(keys: &[(u16, u16)]) -> Result<Crs, String> {
    let key = |k| keys.iter().find(|(id, _)| *id == k).map(|(_, v)| *v);
    if let Some(code) = key(PROJECTED_CS_TYPE) {
        let (number, south) = match code {
            32601..=32660 => (code - 32600, false),
            32701..=32760 => (code - 32700, true),
            other => {
                return Err(format!(
                    "projected coordinate system EPSG:{other} is not UTM on WGS84 (EPSG:326zz or 327zz)"
                ))
            }
        };
        // Any band letter of the right hemisphere gives the same projection.
        let zone = UtmZone {
            number: number as u8,
            letter: if south { 'M' } else { 'N' },
        };
        return Ok(Crs::Utm(zone));
    }
    match (key(GT_MODEL_TYPE), key(GEOGRAPHIC_TYPE)) {
        (Some(2), Some(4326) | None) | (None, Some(4326)) => Ok(Crs::Wgs84),
        (_, Some(other)) => Err(format!("geographic coordinate system EPSG:{other} is not WGS84 (EPSG:4326)")),
        _ => Err("the GeoKeyDirectory names no coordinate system (ProjectedCSTypeGeoKey or GeographicTypeGeoKey)".into()),
    }
}

fn tag_f64s<R: std::io::Read + std::io::Seek>(
    d: &mut Decoder<R>,
    n: u16,
) -> Result<Option<Vec<f64>>, String> {
    match d.find_tag(tag(n)).map_err(|e| e.to_string())? {
        Some(v) => v
            .into_f64_vec()
            .map(Some)
            .map_err(|e| format!("tag {n}: {e}")),
        None => Ok(None),
    }
}

/// Reads a GeoTIFF's first image and its georeferencing.
pub fn read(bytes: &[u8]) -> Result<(Raster, Georef), String> {
    let mut d = Decoder::new(Cursor::new(bytes))
        .map_err(|e| format!("not a TIFF: {e}"))?
        .with_limits(Limits::default());
    let (width, height) = d.dimensions().map_err(|e| e.to_string())?;
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(format!(
            "{width} x {height} pixels: each side must be 1 to {MAX_SIDE}"
        ));
    }
    let dir = match d
        .find_tag(tag(GEO_KEY_DIRECTORY))
        .map_err(|e| e.to_string())?
    {
        Some(v) => v
            .into_u16_vec()
            .map_err(|e| format!("GeoKeyDirectory: {e}"))?,
        None => return Err("no GeoKeyDirectory tag (34735): a plain TIFF, not a GeoTIFF".into()),
    };
    let keys = geo_keys(&dir);
    let crs = crs_of(&keys)?;
    let pixel_is_point = keys
        .iter()
        .any(|&(k, v)| k == GT_RASTER_TYPE && v == RASTER_PIXEL_IS_POINT);
    let mut affine = if let Some(t) = tag_f64s(&mut d, MODEL_TRANSFORMATION)? {
        if t.len() < 8 {
            return Err("ModelTransformation must have 16 values".into());
        }
        [t[0], t[1], t[3], t[4], t[5], t[7]]
    } else {
        let scale = tag_f64s(&mut d, MODEL_PIXEL_SCALE)?
            .ok_or("no ModelPixelScale (33550) or ModelTransformation (34264) tag")?;
        let tie = tag_f64s(&mut d, MODEL_TIEPOINT)?.ok_or("no ModelTiepoint tag (33922)")?;
        if scale.len() < 2 || tie.len() < 6 {
            return Err("ModelPixelScale needs 3 values and ModelTiepoint 6".into());
        }
        let (sx, sy) = (scale[0], scale[1]);
        if !(sx > 0.0 && sy > 0.0 && sx.is_finite() && sy.is_finite()) {
            return Err(format!("ModelPixelScale {sx} x {sy}: must be positive"));
        }
        // Pixel (i, j) of the tiepoint is at (x, y); rows go south.
        let (i, j, x, y) = (tie[0], tie[1], tie[3], tie[4]);
        [sx, 0.0, x - i * sx, 0.0, -sy, y + j * sy]
    };
    if pixel_is_point {
        // The transform maps pixel centres: shift it to corners.
        let [a, b, c, dd, e, f] = affine;
        affine = [a, b, c - 0.5 * a - 0.5 * b, dd, e, f - 0.5 * dd - 0.5 * e];
    }
    let colour = d.colortype().map_err(|e| e.to_string())?;
    let data = match d.read_image().map_err(|e| format!("pixels: {e}"))? {
        DecodingResult::U8(v) => v,
        _ => return Err(format!("{colour:?} samples: only 8-bit images are shown")),
    };
    let n = width as usize * height as usize;
    let rgba = match colour {
        ColorType::RGB(8) => data
            .chunks_exact(3)
            .flat_map(|p| [p[0], p[1], p[2], 255])
            .collect(),
        ColorType::RGBA(8) => data,
        ColorType::Gray(8) => data.iter().flat_map(|&g| [g, g, g, 255]).collect(),
        other => {
            return Err(format!(
                "colour type {other:?}: use 8-bit grey, RGB or RGBA"
            ))
        }
    };
    let rgba: Vec<u8> = rgba;
    if rgba.len() != n * 4 {
        return Err("the pixel data is shorter than the image".into());
    }
    Ok((
        Raster {
            width,
            height,
            rgba,
        },
        Georef { affine, crs },
    ))
}

/// Writes an RGB8 GeoTIFF, north up: `north_west` is the corner of the
/// first pixel in `crs`'s units and `pixel` its size (x, y).
pub fn write_rgb(
    width: u32,
    height: u32,
    rgb: &[u8],
    crs: Crs,
    north_west: (f64, f64),
    pixel: (f64, f64),
) -> Result<Vec<u8>, String> {
    let mut out = Cursor::new(Vec::new());
    {
        let mut tiff = TiffEncoder::new(&mut out).map_err(|e| e.to_string())?;
        let mut image = tiff
            .new_image::<colortype::RGB8>(width, height)
            .map_err(|e| e.to_string())?;
        let (model, code_key, code) = match crs {
            Crs::Wgs84 => (2u16, GEOGRAPHIC_TYPE, 4326u16),
            Crs::Utm(zone) => (
                1u16,
                PROJECTED_CS_TYPE,
                if zone.letter < 'N' { 32700 } else { 32600 } + u16::from(zone.number),
            ),
        };
        // Version 1.1.0, 3 keys: model type, raster type (PixelIsArea), the CRS.
        let keys: [u16; 16] = [
            1,
            1,
            0,
            3,
            GT_MODEL_TYPE,
            0,
            1,
            model,
            GT_RASTER_TYPE,
            0,
            1,
            1,
            code_key,
            0,
            1,
            code,
        ];
        let enc = image.encoder();
        enc.write_tag(tag(MODEL_PIXEL_SCALE), &[pixel.0, pixel.1, 0.0][..])
            .map_err(|e| e.to_string())?;
        enc.write_tag(
            tag(MODEL_TIEPOINT),
            &[0.0, 0.0, 0.0, north_west.0, north_west.1, 0.0][..],
        )
        .map_err(|e| e.to_string())?;
        enc.write_tag(tag(GEO_KEY_DIRECTORY), &keys[..])
            .map_err(|e| e.to_string())?;
        image.write_data(rgb).map_err(|e| e.to_string())?;
    }
    Ok(out.into_inner())
}
