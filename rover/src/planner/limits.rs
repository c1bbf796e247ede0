//! What a map may cost: the caps every map built from client input must
//! pass before anything is checked pairwise or rasterised, so that no body
//! (Map Tool save or preview, GeoJSON or `.plan` import) can buy more CPU
//! than a normal map needs. Zone names are limited here too: they travel to
//! every page that shows the map.

use super::map_file::{Zone, ZoneShape};

/// Most zones one map may have.
pub const MAX_ZONES: usize = 500;
/// Most vertices in one zone (all rings of a polygon together). The
/// self-crossing check is quadratic in this.
pub const MAX_ZONE_VERTICES: usize = 2_000;
/// Most vertices in one map, all zones together.
pub const MAX_MAP_VERTICES: usize = 20_000;
/// Most characters in a zone name.
pub const MAX_NAME_CHARS: usize = 64;
/// Most cell tests the rasteriser may do for one map (window cells swept
/// plus the cells in each edge's band); a few hundred milliseconds.
pub const MAX_RASTER_WORK: u64 = 64_000_000;

/// A limit a map went past: the field (JSON path) and a message naming the
/// limit.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitError {
    pub field: String,
    pub message: String,
}

fn limit(field: String, message: String) -> LimitError {
    LimitError { field, message }
}

/// A zone name: 1 to 64 printable characters (no control characters).
pub fn check_zone_name(name: &str) -> Result<(), String> {
    if name.trim().is_empty() {
        return Err("a zone needs a name".into());
    }
    let n = name.chars().count();
    if n > MAX_NAME_CHARS {
        return Err(format!(
            "the name has {n} characters, more than the {MAX_NAME_CHARS} allowed"
        ));
    }
    if let Some(c) = name.chars().find(|c| c.is_control()) {
        return Err(format!(
            "the name holds the control character U+{:04X}; names are printable text",
            u32::from(c)
        ));
    }
    Ok(())
}

/// How many vertices a zone has.
pub fn vertices(zone: &Zone) -> usize {
    match &zone.shape {
        ZoneShape::Polygon { rings } => rings.iter().map(Vec::len).sum(),
        ZoneShape::Line { points, .. } => points.len(),
        ZoneShape::Circle { .. } => 1,
    }
}

/// Zone count, vertices per zone and per map, and names. Fields are the
/// zones' JSON paths (`zones[3]`, `zones[3].name`).
pub fn check_zone_limits(zones: &[Zone]) -> Result<(), LimitError> {
    if zones.len() > MAX_ZONES {
        return Err(limit(
            "zones".into(),
            format!(
                "{} zones is more than the {MAX_ZONES} allowed per map",
                zones.len()
            ),
        ));
    }
    let mut total = 0;
    for (i, z) in zones.iter().enumerate() {
        let n = vertices(z);
        if n > MAX_ZONE_VERTICES {
            return Err(limit(
                format!("zones[{i}]"),
                format!(
                    "zone {:?} has {n} vertices, more than the {MAX_ZONE_VERTICES} allowed per zone",
                    z.name
                ),
            ));
        }
        total += n;
        check_zone_name(&z.name).map_err(|m| limit(format!("zones[{i}].name"), m))?;
    }
    if total > MAX_MAP_VERTICES {
        return Err(limit(
            "zones".into(),
            format!(
                "the zones have {total} vertices, more than the {MAX_MAP_VERTICES} allowed per map"
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::LatLon;

    fn line(name: &str, n: usize) -> Zone {
        Zone {
            name: name.into(),
            margin_m: 0.0,
            shape: ZoneShape::Line {
                points: (0..n)
                    .map(|i| LatLon::new(39.8, -119.9 + i as f64 * 1e-5))
                    .collect(),
                width_m: 1.0,
            },
        }
    }

    #[test]
    fn each_limit_is_named_with_its_field() {
        assert!(check_zone_limits(&[line("ok", 10)]).is_ok());
        let e = check_zone_limits(&[line("ok", 2), line("big", MAX_ZONE_VERTICES + 1)])
            .expect_err("vertices per zone");
        assert_eq!(e.field, "zones[1]");
        assert!(e.message.contains("allowed per zone"), "{}", e.message);
        let many: Vec<Zone> = (0..11).map(|i| line(&format!("z{i}"), 1_900)).collect();
        let e = check_zone_limits(&many).expect_err("vertices per map");
        assert!(e.message.contains("allowed per map"), "{}", e.message);
        let e = check_zone_limits(&vec![line("z", 2); MAX_ZONES + 1]).expect_err("zones");
        assert_eq!(e.field, "zones");
    }

    #[test]
    fn names_are_short_printable_text() {
        assert!(check_zone_name("<img src=x onerror=\"window.__pwned=1\">").is_ok());
        assert!(check_zone_name(&"é".repeat(64)).is_ok());
        assert!(check_zone_name(&"x".repeat(65)).is_err());
        assert!(check_zone_name("tab\there").is_err());
        assert!(check_zone_name("   ").is_err());
        let e = check_zone_limits(&[line("ok", 2), line("bell\u{7}", 2)]).expect_err("name");
        assert_eq!(e.field, "zones[1].name");
    }
}
