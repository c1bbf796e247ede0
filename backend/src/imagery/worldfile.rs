//! PNG or JPEG with a world file (`.pgw`, `.jgw`, `.pngw`, `.jpgw` or
//! `.wld` beside the image): six numbers, one a line: x pixel size A, the
//! rotation terms D and B, the (negative) y pixel size E, and the x, y of
//! the CENTRE of the top-left pixel C, F. A world file names no coordinate
//! system: a `.prj` beside it naming "UTM zone 11N" (any WKT or plain text
//! with that phrase) makes it UTM; without one, numbers that fit in
//! longitude/latitude are WGS84 degrees, and anything else is refused.

use super::georef::{Crs, Georef};
use rover::geo::UtmZone;

/// The world file's transform in pixel-corner terms.
pub fn parse(text: &str, prj: Option<&str>, file: &str) -> Result<Georef, String> {
    let nums: Vec<f64> = text
        .split_whitespace()
        .enumerate()
        .map(|(i, t)| {
            t.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("{file}: line {}: {t:?} is not a number", i + 1))
        })
        .collect::<Result<_, _>>()?;
    if nums.len() != 6 {
        return Err(format!(
            "{file}: a world file has 6 numbers, this one {}",
            nums.len()
        ));
    }
    let [a, d, b, e, c, f] = [nums[0], nums[1], nums[2], nums[3], nums[4], nums[5]];
    if a * e - b * d == 0.0 {
        return Err(format!(
            "{file}: the pixel sizes make a degenerate transform"
        ));
    }
    // (C, F) is the top-left pixel's centre: move it to the corner.
    let affine = [a, b, c - 0.5 * a - 0.5 * b, d, e, f - 0.5 * d - 0.5 * e];
    let crs = match prj.map(utm_zone_in) {
        Some(Some(zone)) => Crs::Utm(zone),
        Some(None) if prj.is_some_and(|p| p.contains("GEOGCS") && !p.contains("PROJCS")) => Crs::Wgs84,
        Some(None) => {
            return Err(format!(
                "{file}: its .prj names no UTM zone (\"UTM zone 11N\") and is not geographic"
            ))
        }
        None if c.abs() <= 180.0 && f.abs() <= 90.0 => Crs::Wgs84,
        None => {
            return Err(format!(
                "{file}: coordinates ({c}, {f}) are not degrees: add a .prj naming the UTM zone (\"UTM zone 11N\")"
            ))
        }
    };
    Ok(Georef { affine, crs })
}

/// "UTM zone 11N" / "UTM_Zone_11N" / "UTM zone 33S" anywhere in the text.
fn utm_zone_in(prj: &str) -> Option<UtmZone> {
    let lower = prj.to_ascii_lowercase().replace('_', " ");
    let at = lower.find("utm zone ")? + "utm zone ".len();
    let rest = &lower[at..];
    let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
    let number: u8 = digits.parse().ok().filter(|n| (1..=60).contains(n))?;
    let hemi = rest[digits.len()..].chars().next()?;
    let letter = match hemi {
        'n' => 'N',
        's' => 'M',
        _ => return None,
    };
    Some(UtmZone { number, letter })
}

/// The world file names tried beside `image` (same stem).
pub fn candidates(image: &std::path::Path) -> Vec<std::path::PathBuf> {
    let ext = image
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let mut exts = match ext.as_str() {
        "png" => vec!["pgw", "pngw"],
        "jpg" | "jpeg" => vec!["jgw", "jpgw", "jpegw"],
        _ => vec![],
    };
    exts.push("wld");
    exts.into_iter().map(|e| image.with_extension(e)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degrees_without_a_prj_and_utm_with_one() {
        let g = parse("0.00001\n0\n0\n-0.00001\n-119.98\n39.80\n", None, "x.pgw").expect("parses");
        assert_eq!(g.crs, Crs::Wgs84);
        // The centre of pixel (0, 0) is (C, F).
        let (x, y) = g.to_crs(0.5, 0.5);
        assert!((x + 119.98).abs() < 1e-12 && (y - 39.80).abs() < 1e-12);
        let prj = r#"PROJCS["WGS 84 / UTM zone 11N",GEOGCS["WGS 84"]]"#;
        let g = parse("2\n0\n0\n-2\n250001\n4410001\n", Some(prj), "x.jgw").expect("parses");
        assert_eq!(
            g.crs,
            Crs::Utm(UtmZone {
                number: 11,
                letter: 'N'
            })
        );
        assert_eq!(g.to_crs(0.0, 0.0), (250000.0, 4410002.0));
    }

    #[test]
    fn bad_world_files_say_what_and_where() {
        let e = parse("1\n0\n0\n-1\n250000\n", None, "a.pgw").expect_err("five numbers");
        assert!(e.contains("a.pgw") && e.contains("6 numbers"), "{e}");
        let e = parse("1\n0\nzero\n-1\n0\n0\n", None, "b.pgw").expect_err("word");
        assert!(e.contains("line 3"), "{e}");
        let e = parse("2\n0\n0\n-2\n250001\n4410001\n", None, "c.pgw").expect_err("no prj");
        assert!(e.contains(".prj"), "{e}");
    }
}
