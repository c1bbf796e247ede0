//! Where an image's pixels are on the ground: an affine transform from
//! pixel corner coordinates (col, row; (0, 0) the top-left corner of the
//! first pixel) to a coordinate system, WGS84 degrees or one UTM zone, and
//! the re-projection of such an image into a north-up, lat/lon-aligned one
//! that a browser map can stretch between its corners (a UTM image is
//! rotated against lat/lon by the grid convergence: about 2° at White Lake,
//! 50 m over 1.5 km, far beyond a metre).

use rover::geo::{LatLon, Point, UtmZone};

/// The coordinate system of a georeferenced image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Crs {
    /// x = longitude, y = latitude, degrees.
    Wgs84,
    /// x = easting, y = northing, metres.
    Utm(UtmZone),
}

/// x = a*col + b*row + c, y = d*col + e*row + f (pixel corner coordinates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Georef {
    pub affine: [f64; 6],
    pub crs: Crs,
}

/// An RGBA8 image.
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

/// The lat/lon rectangle an overlay covers.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LatLonBounds {
    pub south: f64,
    pub west: f64,
    pub north: f64,
    pub east: f64,
}

impl Georef {
    /// Coordinates (in the CRS) of pixel corner position (col, row).
    pub fn to_crs(&self, col: f64, row: f64) -> (f64, f64) {
        let [a, b, c, d, e, f] = self.affine;
        (a * col + b * row + c, d * col + e * row + f)
    }

    /// The pixel position of CRS coordinates, or None if the transform is singular.
    pub fn to_pixel(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let [a, b, c, d, e, f] = self.affine;
        let det = a * e - b * d;
        if det.abs() < 1e-30 {
            return None;
        }
        let (dx, dy) = (x - c, y - f);
        Some(((e * dx - b * dy) / det, (a * dy - d * dx) / det))
    }

    /// Lat/lon of a pixel position.
    pub fn lat_lon(&self, col: f64, row: f64) -> Option<LatLon> {
        let (x, y) = self.to_crs(col, row);
        match self.crs {
            Crs::Wgs84 => Some(LatLon::new(y, x)),
            Crs::Utm(zone) => zone.to_lat_lon(Point::new(x, y)).ok(),
        }
    }

    /// The pixel position of a lat/lon.
    pub fn pixel_of(&self, p: LatLon) -> Option<(f64, f64)> {
        match self.crs {
            Crs::Wgs84 => self.to_pixel(p.lon, p.lat),
            Crs::Utm(zone) => {
                let q = zone.to_point(p).ok()?;
                self.to_pixel(q.x, q.y)
            }
        }
    }
}

/// Re-projects `raster` into a lat/lon-aligned image of about the same
/// number of pixels (nearest neighbour; outside the source is transparent).
pub fn reproject(raster: &Raster, georef: &Georef) -> Result<(Raster, LatLonBounds), String> {
    let (w, h) = (f64::from(raster.width), f64::from(raster.height));
    let mut b = LatLonBounds {
        south: f64::MAX,
        west: f64::MAX,
        north: f64::MIN,
        east: f64::MIN,
    };
    // The edges, sampled: a projected image's edges are not straight in lat/lon.
    for i in 0..=16 {
        let t = f64::from(i) / 16.0;
        for (col, row) in [(t * w, 0.0), (t * w, h), (0.0, t * h), (w, t * h)] {
            let ll = georef
                .lat_lon(col, row)
                .ok_or_else(|| format!("pixel ({col:.0}, {row:.0}) is not on the earth"))?;
            ll.validate().map_err(|e| e.to_string())?;
            b.south = b.south.min(ll.lat);
            b.north = b.north.max(ll.lat);
            b.west = b.west.min(ll.lon);
            b.east = b.east.max(ll.lon);
        }
    }
    if b.north - b.south <= 0.0 || b.east - b.west <= 0.0 {
        return Err("the image covers no area".into());
    }
    // Keep the pixel count: the aspect of the lat/lon box, in ground metres.
    let ground_w = (b.east - b.west) * b.south.to_radians().cos().max(0.01);
    let ground_h = b.north - b.south;
    // Keep the source's resolution: a rotated image's box is larger than
    // the image, so the box gets more pixels (its area over the image's).
    let corner = |col: f64, row: f64| {
        georef
            .lat_lon(col, row)
            .map(|ll| (ll.lon * b.south.to_radians().cos().max(0.01), ll.lat))
            .ok_or_else(|| format!("pixel ({col:.0}, {row:.0}) is not on the earth"))
    };
    let c = [
        corner(0.0, 0.0)?,
        corner(w, 0.0)?,
        corner(w, h)?,
        corner(0.0, h)?,
    ];
    let image_area = (0..4)
        .map(|i| {
            let (p, q) = (c[i], c[(i + 1) % 4]);
            p.0 * q.1 - q.0 * p.1
        })
        .sum::<f64>()
        .abs()
        / 2.0;
    let grow = if image_area > 0.0 {
        (ground_w * ground_h / image_area).clamp(1.0, 4.0)
    } else {
        1.0
    };
    let pixels = w * h * grow;
    let out_w = (pixels * ground_w / ground_h)
        .sqrt()
        .round()
        .clamp(1.0, 16384.0);
    let out_h = (pixels / out_w).round().clamp(1.0, 16384.0);
    let (ow, oh) = (out_w as u32, out_h as u32);
    let mut rgba = vec![0u8; ow as usize * oh as usize * 4];
    let dlat = (b.north - b.south) / out_h;
    let dlon = (b.east - b.west) / out_w;
    for row in 0..oh {
        let lat = b.north - (f64::from(row) + 0.5) * dlat;
        for col in 0..ow {
            let lon = b.west + (f64::from(col) + 0.5) * dlon;
            let Some((sc, sr)) = georef.pixel_of(LatLon::new(lat, lon)) else {
                continue;
            };
            if sc < 0.0 || sr < 0.0 || sc >= w || sr >= h {
                continue;
            }
            let si = (sr as usize * raster.width as usize + sc as usize) * 4;
            let oi = (row as usize * ow as usize + col as usize) * 4;
            rgba[oi..oi + 4].copy_from_slice(&raster.rgba[si..si + 4]);
        }
    }
    Ok((
        Raster {
            width: ow,
            height: oh,
            rgba,
        },
        b,
    ))
}

/// Lat/lon of the centre of pixel (col, row) of an overlay covering `b`.
pub fn overlay_pixel_centre(overlay: &Raster, b: &LatLonBounds, col: u32, row: u32) -> LatLon {
    LatLon::new(
        b.north - (f64::from(row) + 0.5) * (b.north - b.south) / f64::from(overlay.height),
        b.west + (f64::from(col) + 0.5) * (b.east - b.west) / f64::from(overlay.width),
    )
}
