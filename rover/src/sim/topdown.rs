//! A top-down picture of the simulated world, as an aerial photo of the
//! field would show it: the lake bed (a pale, mottled playa), low hills
//! away from the start (darker, shaded), the map's no-go features (a line
//! zone is a dark ditch or road, a polygon is brush, a circle a mound),
//! the scenario's obstacles (orange cones) and the flag. The image is
//! north-up in the map's UTM zone, so a GeoTIFF writer only has to state
//! its corner and pixel size. It is decoration for the console, drawn
//! from the same data the simulation uses; nothing reads it back.

use crate::geo::{LatLon, Point, UtmZone};
use crate::planner::{Map, ZoneShape};
use crate::sim::Scenario;

/// An RGB8 image, north up, with its place on the ground.
#[derive(Debug, Clone)]
pub struct TopDown {
    pub width: u32,
    pub height: u32,
    /// Row-major RGB, the first row the northern edge.
    pub rgb: Vec<u8>,
    pub zone: UtmZone,
    /// UTM easting/northing of the north-west corner of the first pixel.
    pub north_west: Point,
    /// Ground size of a pixel, metres (square pixels).
    pub pixel_m: f64,
}

impl TopDown {
    /// UTM position of the centre of pixel (col, row).
    pub fn pixel_centre(&self, col: u32, row: u32) -> Point {
        Point::new(
            self.north_west.x + (f64::from(col) + 0.5) * self.pixel_m,
            self.north_west.y - (f64::from(row) + 0.5) * self.pixel_m,
        )
    }
}

/// Pixels along the longer side at most: 2 m per pixel over a 2-3 km map.
const MAX_SIDE_PX: f64 = 1600.0;
const MIN_PIXEL_M: f64 = 1.0;

/// A zone's footprint in UTM metres, for per-pixel tests.
enum Footprint {
    Polygon(Vec<Vec<Point>>),
    Line(Vec<Point>, f64),
    Circle(Point, f64),
}

fn footprint(zone: UtmZone, shape: &ZoneShape) -> Option<Footprint> {
    let pt = |p: &LatLon| zone.to_point(*p).ok();
    Some(match shape {
        ZoneShape::Polygon { rings } => Footprint::Polygon(
            rings
                .iter()
                .map(|r| r.iter().map(pt).collect::<Option<Vec<_>>>())
                .collect::<Option<Vec<_>>>()?,
        ),
        ZoneShape::Line { points, width_m } => Footprint::Line(
            points.iter().map(pt).collect::<Option<Vec<_>>>()?,
            width_m / 2.0,
        ),
        ZoneShape::Circle { center, radius_m } => Footprint::Circle(pt(center)?, *radius_m),
    })
}

fn inside_ring(p: Point, ring: &[Point]) -> bool {
    let mut inside = false;
    let n = ring.len();
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + n - 1) % n]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
    }
    inside
}

fn segment_distance(p: Point, a: Point, b: Point) -> f64 {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.x - a.x) * dx + (p.y - a.y) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(Point::new(a.x + t * dx, a.y + t * dy))
}

impl Footprint {
    fn contains(&self, p: Point) -> bool {
        match self {
            Footprint::Polygon(rings) => {
                rings.first().is_some_and(|outer| inside_ring(p, outer))
                    && !rings.iter().skip(1).any(|hole| inside_ring(p, hole))
            }
            Footprint::Line(points, half) => points
                .windows(2)
                .any(|w| segment_distance(p, w[0], w[1]) <= *half),
            Footprint::Circle(c, r) => p.distance(*c) <= *r,
        }
    }
}

/// A value in [0, 1) from integer coordinates and a seed (no random stream).
fn hash01(x: i64, y: i64, seed: u64) -> f64 {
    let mut h = seed ^ 0x9e37_79b9_7f4a_7c15;
    for v in [x as u64, y as u64] {
        h ^= v.wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h = (h ^ (h >> 31)).wrapping_mul(0x94d0_49bb_1331_11eb);
    }
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth noise: bilinear interpolation of hashed lattice values.
fn value_noise(x: f64, y: f64, cell: f64, seed: u64) -> f64 {
    let (fx, fy) = (x / cell, y / cell);
    let (ix, iy) = (fx.floor() as i64, fy.floor() as i64);
    let (tx, ty) = (fx - fx.floor(), fy - fy.floor());
    let s = |t: f64| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (s(tx), s(ty));
    let v00 = hash01(ix, iy, seed);
    let v10 = hash01(ix + 1, iy, seed);
    let v01 = hash01(ix, iy + 1, seed);
    let v11 = hash01(ix + 1, iy + 1, seed);
    let top = v00 + (v10 - v00) * sx;
    let bottom = v01 + (v11 - v01) * sx;
    top + (bottom - top) * sy
}

/// Renders the world of `scenario` over `map`'s extent.
pub fn render(scenario: &Scenario, map: &Map, seed: u64) -> TopDown {
    let zone = map.zone;
    let extent_w = map.grid.width() as f64 * map.cell_m;
    let extent_h = map.grid.height() as f64 * map.cell_m;
    let pixel_m = (extent_w.max(extent_h) / MAX_SIDE_PX).max(MIN_PIXEL_M);
    let width = (extent_w / pixel_m).ceil().max(1.0) as u32;
    let height = (extent_h / pixel_m).ceil().max(1.0) as u32;
    let north_west = Point::new(map.origin.x, map.origin.y + f64::from(height) * pixel_m);
    let start = zone
        .to_point(LatLon::new(scenario.start.lat, scenario.start.lon))
        .unwrap_or(map.origin);
    let footprints: Vec<(usize, Footprint)> = map
        .zones
        .iter()
        .enumerate()
        .filter_map(|(i, z)| footprint(zone, &z.shape).map(|f| (i, f)))
        .collect();
    let obstacles: Vec<(Point, f64)> = scenario
        .obstacles
        .iter()
        .filter_map(|o| {
            zone.to_point(LatLon::new(o.lat, o.lon))
                .ok()
                .map(|p| (p, o.radius_m.max(pixel_m)))
        })
        .collect();
    let flag = zone
        .to_point(LatLon::new(scenario.flag.lat, scenario.flag.lon))
        .ok();

    let mut image = TopDown {
        width,
        height,
        rgb: vec![0; width as usize * height as usize * 3],
        zone,
        north_west,
        pixel_m,
    };
    for row in 0..height {
        for col in 0..width {
            let p = image.pixel_centre(col, row);
            let colour = ground(p, start, seed);
            let colour = footprints
                .iter()
                .find(|(_, f)| f.contains(p))
                .map_or(colour, |(i, f)| feature(f, *i, colour));
            let colour = if obstacles.iter().any(|(o, r)| p.distance(*o) <= *r) {
                [240, 110, 20]
            } else if flag.is_some_and(|f| p.distance(f) <= pixel_m.max(1.5)) {
                [210, 0, 0]
            } else {
                colour
            };
            let i = (row as usize * width as usize + col as usize) * 3;
            image.rgb[i..i + 3].copy_from_slice(&colour);
        }
    }
    image
}

/// The playa: pale and mottled near the start, rising into darker, shaded
/// hills where a slow noise field is high and far enough from the start.
fn ground(p: Point, start: Point, seed: u64) -> [u8; 3] {
    let mottle = value_noise(p.x, p.y, 25.0, seed) - 0.5;
    let grain = hash01(p.x.floor() as i64, p.y.floor() as i64, seed ^ 7) - 0.5;
    let far = ((p.distance(start) - 700.0) / 500.0).clamp(0.0, 1.0);
    let hill = (value_noise(p.x, p.y, 600.0, seed ^ 11) - 0.45).max(0.0) * 2.0 * far;
    // Light from the north-west: slopes facing it are brighter.
    let slope = value_noise(p.x - 20.0, p.y + 20.0, 600.0, seed ^ 11)
        - value_noise(p.x + 20.0, p.y - 20.0, 600.0, seed ^ 11);
    let shade = 1.0 + slope * 4.0 * far;
    let base = [200.0, 184.0, 156.0];
    let hill_colour = [120.0, 104.0, 80.0];
    let mut out = [0u8; 3];
    for c in 0..3 {
        let v = (base[c] * (1.0 - hill.min(1.0)) + hill_colour[c] * hill.min(1.0)) * shade
            + mottle * 18.0
            + grain * 8.0;
        out[c] = v.clamp(0.0, 255.0) as u8;
    }
    out
}

/// A no-go feature, tinted over the ground so the texture still shows.
fn feature(f: &Footprint, index: usize, ground: [u8; 3]) -> [u8; 3] {
    let tint: [f64; 3] = match f {
        Footprint::Line(..) => [70.0, 64.0, 58.0],
        Footprint::Polygon(..) => [96.0, 110.0, 64.0],
        Footprint::Circle(..) => [150.0, 110.0, 70.0],
    };
    let k = if index.is_multiple_of(2) { 0.75 } else { 0.7 };
    let mut out = [0u8; 3];
    for c in 0..3 {
        out[c] = (f64::from(ground[c]) * (1.0 - k) + tint[c] * k).clamp(0.0, 255.0) as u8;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn white_lake() -> (Scenario, Map) {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
        let scenario =
            Scenario::load(&std::path::Path::new(root).join("scenarios/white_lake.toml"))
                .expect("scenario");
        let map = Map::load(std::path::Path::new(root).join("maps/white_lake.json")).expect("map");
        (scenario, map)
    }

    #[test]
    fn the_picture_covers_the_map_and_draws_its_line_zone_and_the_flag() {
        let (scenario, map) = white_lake();
        let img = render(&scenario, &map, 1);
        assert!(
            img.width > 100 && img.height > 100,
            "{}x{}",
            img.width,
            img.height
        );
        // The south-west corner is the map's origin.
        let sw = img.pixel_centre(0, img.height - 1);
        assert!((sw.x - map.origin.x - img.pixel_m / 2.0).abs() < 1e-6);
        assert!((sw.y - map.origin.y - img.pixel_m / 2.0).abs() < 1e-6);
        let at = |p: Point| {
            let col = ((p.x - img.north_west.x) / img.pixel_m) as usize;
            let row = ((img.north_west.y - p.y) / img.pixel_m) as usize;
            let i = (row * img.width as usize + col) * 3;
            [img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]]
        };
        let flag = map
            .zone
            .to_point(LatLon::new(scenario.flag.lat, scenario.flag.lon))
            .expect("flag");
        assert_eq!(at(flag), [210, 0, 0], "the flag is drawn where it is");
        // A point on the map's line zone is darker than the playa at the start.
        let ZoneShape::Line { points, .. } = &map.zones[0].shape else {
            panic!("white_lake's zone is a line")
        };
        let on_line = map.zone.to_point(points[0]).expect("point");
        let start = map
            .zone
            .to_point(LatLon::new(scenario.start.lat, scenario.start.lon))
            .expect("start");
        let sum = |c: [u8; 3]| c.iter().map(|&v| u32::from(v)).sum::<u32>();
        assert!(sum(at(on_line)) + 120 < sum(at(Point::new(start.x + 30.0, start.y))));
        // Same seed, same picture.
        assert_eq!(render(&scenario, &map, 1).rgb, img.rgb);
    }
}
