//! A known pixel lands at the right lat/lon (within 1 m) through every
//! format: GeoTIFF in UTM and in WGS84, PNG with a degree world file, JPEG
//! with a UTM world file and .prj, and an MBTiles tile. Each image is made
//! here with one red mark at a place computed independently, read back
//! through the catalog as the server serves it, and the mark looked for.

use super::georef::{overlay_pixel_centre, Crs, LatLonBounds, Raster};
use super::*;
use rover::geo::{LatLon, Point, UtmZone};

const ZONE: UtmZone = UtmZone {
    number: 11,
    letter: 'S',
};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("comeback-imagery-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch");
    dir
}

fn metres(a: LatLon, b: LatLon) -> f64 {
    let (p, q) = (ZONE.to_point(a).expect("a"), ZONE.to_point(b).expect("b"));
    p.distance(q)
}

/// Centroid of the overlay pixels that look red, as a lat/lon.
fn red_mark(r: &Raster, b: &LatLonBounds) -> LatLon {
    let (mut lat, mut lon, mut n) = (0.0, 0.0, 0.0);
    for row in 0..r.height {
        for col in 0..r.width {
            let i = (row as usize * r.width as usize + col as usize) * 4;
            let p = &r.rgba[i..i + 4];
            if p[3] > 0 && p[0] > 180 && p[1] < 90 && p[2] < 90 {
                let c = overlay_pixel_centre(r, b, col, row);
                lat += c.lat;
                lon += c.lon;
                n += 1.0;
            }
        }
    }
    assert!(n > 0.0, "no red mark in the served image");
    LatLon::new(lat / n, lon / n)
}

/// An RGB image, grey, with a red square of `size` pixels whose top-left pixel is (col, row).
fn marked_rgb(w: u32, h: u32, col: u32, row: u32, size: u32) -> Vec<u8> {
    let mut rgb = vec![128u8; w as usize * h as usize * 3];
    for y in row..row + size {
        for x in col..col + size {
            let i = (y as usize * w as usize + x as usize) * 3;
            rgb[i..i + 3].copy_from_slice(&[255, 0, 0]);
        }
    }
    rgb
}

fn served(dir: &Path, name: &str) -> (Raster, LatLonBounds, Entry) {
    let catalog = Catalog::new(vec![dir.to_path_buf()]);
    let entry = catalog
        .list()
        .into_iter()
        .find(|e| e.name == name)
        .expect("listed");
    assert_eq!(entry.error, None, "{entry:?}");
    let png = catalog.image_png(name).expect("served");
    let img = image::load_from_memory(&png).expect("png").to_rgba8();
    let raster = Raster {
        width: img.width(),
        height: img.height(),
        rgba: img.into_raw(),
    };
    let bounds = entry.bounds.expect("bounds");
    (raster, bounds, entry)
}

#[test]
fn geotiff_in_utm_puts_a_pixel_within_a_metre() {
    let dir = scratch("tif-utm");
    // 1 m pixels, the north-west corner at E 250000, N 4410000 (zone 11).
    let (w, h, col, row) = (300, 200, 137, 81);
    let bytes = write_rgb_utm(w, h, col, row);
    std::fs::write(dir.join("field.tif"), bytes).expect("write");
    let (r, b, entry) = served(&dir, "field.tif");
    assert_eq!(entry.kind, "geotiff");
    let want = ZONE
        .to_lat_lon(Point::new(
            250_000.0 + f64::from(col) + 0.5,
            4_410_000.0 - f64::from(row) - 0.5,
        ))
        .expect("lat/lon");
    let got = red_mark(&r, &b);
    let d = metres(got, want);
    assert!(
        d < 1.0,
        "the mark is {d:.2} m from where it belongs ({got:?} vs {want:?})"
    );
}

fn write_rgb_utm(w: u32, h: u32, col: u32, row: u32) -> Vec<u8> {
    geotiff::write_rgb(
        w,
        h,
        &marked_rgb(w, h, col, row, 1),
        Crs::Utm(ZONE),
        (250_000.0, 4_410_000.0),
        (1.0, 1.0),
    )
    .expect("geotiff")
}

#[test]
fn geotiff_in_wgs84_puts_a_pixel_within_a_metre() {
    let dir = scratch("tif-wgs84");
    let (w, h, col, row) = (200, 200, 50, 120);
    let step = 1e-5;
    let bytes = geotiff::write_rgb(
        w,
        h,
        &marked_rgb(w, h, col, row, 1),
        Crs::Wgs84,
        (-119.98, 39.80),
        (step, step),
    )
    .expect("geotiff");
    std::fs::write(dir.join("wgs.tiff"), bytes).expect("write");
    let (r, b, _) = served(&dir, "wgs.tiff");
    let want = LatLon::new(
        39.80 - (f64::from(row) + 0.5) * step,
        -119.98 + (f64::from(col) + 0.5) * step,
    );
    let d = metres(red_mark(&r, &b), want);
    assert!(d < 1.0, "{d:.2} m off");
}

#[test]
fn png_with_a_degree_world_file_puts_a_pixel_within_a_metre() {
    let dir = scratch("png");
    let (w, h, col, row) = (240u32, 160u32, 200u32, 30u32);
    let rgb = marked_rgb(w, h, col, row, 1);
    image::save_buffer(
        dir.join("photo.png"),
        &rgb,
        w,
        h,
        image::ExtendedColorType::Rgb8,
    )
    .expect("png");
    // World file: pixel sizes, no rotation, the CENTRE of the top-left pixel.
    let (dx, dy) = (1.2e-5, 0.9e-5);
    let (c, f) = (-119.975 + dx / 2.0, 39.795 - dy / 2.0);
    std::fs::write(
        dir.join("photo.pgw"),
        format!("{dx}\n0\n0\n-{dy}\n{c}\n{f}\n"),
    )
    .expect("pgw");
    let (r, b, entry) = served(&dir, "photo.png");
    assert_eq!(entry.kind, "image+world");
    let want = LatLon::new(
        39.795 - (f64::from(row) + 0.5) * dy,
        -119.975 + (f64::from(col) + 0.5) * dx,
    );
    let d = metres(red_mark(&r, &b), want);
    assert!(d < 1.0, "{d:.2} m off");
}

#[test]
fn jpeg_with_a_utm_world_file_and_prj_puts_a_mark_within_a_metre() {
    let dir = scratch("jpg");
    // JPEG is lossy: a 4 x 4 pixel mark of 0.5 m pixels, found by its centroid.
    let (w, h, col, row) = (400u32, 300u32, 60u32, 222u32);
    let rgb = marked_rgb(w, h, col, row, 4);
    image::save_buffer(
        dir.join("drone.jpg"),
        &rgb,
        w,
        h,
        image::ExtendedColorType::Rgb8,
    )
    .expect("jpg");
    let (e0, n0) = (251_000.0, 4_409_500.0);
    std::fs::write(
        dir.join("drone.jgw"),
        format!("0.5\n0\n0\n-0.5\n{}\n{}\n", e0 + 0.25, n0 - 0.25),
    )
    .expect("jgw");
    std::fs::write(
        dir.join("drone.prj"),
        r#"PROJCS["WGS 84 / UTM zone 11N",GEOGCS["WGS 84"]]"#,
    )
    .expect("prj");
    let (r, b, _) = served(&dir, "drone.jpg");
    let want = ZONE
        .to_lat_lon(Point::new(
            e0 + f64::from(col) * 0.5 + 1.0,
            n0 - f64::from(row) * 0.5 - 1.0,
        ))
        .expect("lat/lon");
    let d = metres(red_mark(&r, &b), want);
    assert!(d < 1.0, "{d:.2} m off");
}

/// XYZ tile and pixel of a lat/lon at zoom z (the slippy-map formulas).
fn tile_pixel(p: LatLon, z: u8) -> (u32, u32, u32, u32) {
    let n = f64::from(1u32 << z) * 256.0;
    let x = (p.lon + 180.0) / 360.0 * n;
    let lat = p.lat.to_radians();
    let y = (1.0 - (lat.tan() + 1.0 / lat.cos()).ln() / std::f64::consts::PI) / 2.0 * n;
    (
        (x / 256.0) as u32,
        (y / 256.0) as u32,
        (x % 256.0) as u32,
        (y % 256.0) as u32,
    )
}

fn pixel_lat_lon(z: u8, tx: u32, ty: u32, px: u32, py: u32) -> LatLon {
    let n = f64::from(1u32 << z) * 256.0;
    let x = f64::from(tx) * 256.0 + f64::from(px) + 0.5;
    let y = f64::from(ty) * 256.0 + f64::from(py) + 0.5;
    let lon = x / n * 360.0 - 180.0;
    let lat = (std::f64::consts::PI * (1.0 - 2.0 * y / n))
        .sinh()
        .atan()
        .to_degrees();
    LatLon::new(lat, lon)
}

#[test]
fn mbtiles_serve_the_tile_whose_pixel_is_the_landmark() {
    let dir = scratch("mbtiles");
    let landmark = LatLon::new(39.7975, -119.966);
    let z = 18;
    let (tx, ty, px, py) = tile_pixel(landmark, z);
    let rgb = marked_rgb(256, 256, px, py, 1);
    let mut png = Vec::new();
    {
        use image::ImageEncoder as _;
        image::codecs::png::PngEncoder::new(&mut png)
            .write_image(&rgb, 256, 256, image::ExtendedColorType::Rgb8)
            .expect("png");
    }
    let path = dir.join("cache.mbtiles");
    {
        let db = rusqlite::Connection::open(&path).expect("db");
        db.execute_batch(
            "CREATE TABLE metadata (name TEXT, value TEXT);
             CREATE TABLE tiles (zoom_level INTEGER, tile_column INTEGER, tile_row INTEGER, tile_data BLOB);
             INSERT INTO metadata VALUES ('format', 'png'), ('bounds', '-119.99,39.78,-119.95,39.81'), ('minzoom', '14'), ('maxzoom', '18');",
        )
        .expect("schema");
        // MBTiles rows count from the south.
        let row = (1u32 << z) - 1 - ty;
        db.execute(
            "INSERT INTO tiles VALUES (?1, ?2, ?3, ?4)",
            rusqlite::params![z, tx, row, png],
        )
        .expect("tile");
    }
    let catalog = Catalog::new(vec![dir.clone()]);
    let entry = catalog.list().pop().expect("listed");
    assert_eq!(entry.kind, "mbtiles");
    assert_eq!(
        entry.tiles.as_ref().map(|t| (t.minzoom, t.maxzoom)),
        Some((14, 18))
    );
    let b = entry.bounds.expect("bounds");
    assert!((b.west + 119.99).abs() < 1e-9 && (b.north - 39.81).abs() < 1e-9);
    let (bytes, format) = catalog
        .tile("cache.mbtiles", z, tx, ty)
        .expect("the tile at XYZ");
    assert_eq!(format, "png");
    let img = image::load_from_memory(&bytes).expect("png").to_rgba8();
    let (mx, my) = img
        .enumerate_pixels()
        .find(|(_, _, p)| p[0] == 255 && p[1] == 0)
        .map(|(x, y, _)| (x, y))
        .expect("red pixel");
    let d = metres(pixel_lat_lon(z, tx, ty, mx, my), landmark);
    assert!(d < 1.0, "{d:.2} m off");
    assert!(matches!(
        catalog.tile("cache.mbtiles", z, tx, ty + 1),
        Err(Problem::NotFound(_))
    ));
    assert!(matches!(
        catalog.tile("cache.mbtiles", 3, 100, 0),
        Err(Problem::Bad(_))
    ));
}

#[test]
fn bad_files_are_listed_with_what_is_wrong_and_names_are_checked() {
    let dir = scratch("bad");
    std::fs::write(dir.join("plain.tif"), b"not a tiff at all").expect("write");
    image::save_buffer(
        dir.join("lonely.png"),
        &[0u8; 12],
        2,
        2,
        image::ExtendedColorType::Rgb8,
    )
    .expect("png");
    std::fs::write(dir.join("junk.mbtiles"), b"SQLite? no").expect("write");
    let catalog = Catalog::new(vec![dir.clone()]);
    let list = catalog.list();
    let error = |n: &str| {
        list.iter()
            .find(|e| e.name == n)
            .and_then(|e| e.error.clone())
            .unwrap_or_default()
    };
    assert!(error("plain.tif").contains("plain.tif"), "{list:?}");
    assert!(error("lonely.png").contains("no world file"), "{list:?}");
    assert!(!error("junk.mbtiles").is_empty(), "{list:?}");
    assert!(matches!(
        catalog.image_png("lonely.png"),
        Err(Problem::Unusable(_))
    ));
    for bad in ["../x.tif", ".hidden.tif", "a b.tif", "x.exe", ""] {
        assert!(
            matches!(check_file_name(bad), Err(Problem::Bad(_))),
            "{bad}"
        );
    }
    assert!(matches!(catalog.store("x.tif", b"1", false), Ok(Some(_))));
    assert!(matches!(
        catalog.store("x.tif", b"1", false),
        Err(Problem::Exists(_))
    ));
}

#[test]
fn the_simulators_picture_is_a_geotiff_over_the_map() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let scenario =
        rover::sim::Scenario::load(&root.join("scenarios/white_lake_demo.toml")).expect("scenario");
    let map = rover::mission::load_scenario_map(&scenario)
        .expect("map")
        .expect("a map");
    let dir = scratch("sim");
    let path = write_sim_picture(&scenario, &map, &dir).expect("written");
    assert_eq!(
        path.file_name().and_then(|n| n.to_str()),
        Some("white_lake_demo_sim.tif")
    );
    let (r, b, _) = served(&dir, "white_lake_demo_sim.tif");
    // The flag is drawn pure red where the scenario puts it.
    let flag = LatLon::new(scenario.flag.lat, scenario.flag.lon);
    let d = metres(red_mark(&r, &b), flag);
    assert!(d < 2.0, "the flag is {d:.2} m off");
    assert!(b.south <= map.bounds.south + 1e-3 && b.north >= map.bounds.north - 1e-3);
}
