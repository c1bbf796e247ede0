//! Checks a set of no-go zones against the map's bounds before anything is
//! rasterised or saved: every problem of every zone, so the Map Tool can
//! show each one next to its zone. Self-intersecting polygons, empty or
//! degenerate shapes and zones wholly outside the bounds are refused; a
//! zone that only partly leaves the bounds is a warning (its cells outside
//! are simply not on the map).

use super::map_file::{Bounds, Zone, ZoneShape};
use crate::geo::LatLon;
use serde::Serialize;

/// One offending zone.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ZoneProblem {
    pub index: usize,
    pub name: String,
    pub message: String,
}

/// Problems (refuse) and warnings (tell) for `zones` within `bounds`.
pub fn check_zones(zones: &[Zone], bounds: &Bounds) -> (Vec<ZoneProblem>, Vec<String>) {
    let mut problems = Vec::new();
    let mut warnings = Vec::new();
    for (index, zone) in zones.iter().enumerate() {
        let problem = |message: String| ZoneProblem {
            index,
            name: zone.name.clone(),
            message,
        };
        if let Err(message) = super::limits::check_zone_name(&zone.name) {
            problems.push(problem(message));
        }
        let points = points_of(zone);
        if let Some(bad) = points.iter().find(|p| p.validate().is_err()) {
            problems.push(problem(format!(
                "coordinates out of range: {}, {}",
                bad.lat, bad.lon
            )));
            continue;
        }
        if let Err(message) = check_shape(&zone.shape) {
            problems.push(problem(message));
            continue;
        }
        let inside = points.iter().filter(|p| bounds.contains(**p)).count();
        if inside == 0 && !shape_overlaps_bounds(zone, bounds) {
            problems.push(problem(
                "the zone lies wholly outside the map's bounds".into(),
            ));
        } else if inside < points.len() {
            warnings.push(format!(
                "zone {:?} reaches outside the map's bounds; only the part inside is on the map",
                zone.name
            ));
        }
    }
    (problems, warnings)
}

fn points_of(zone: &Zone) -> Vec<LatLon> {
    match &zone.shape {
        ZoneShape::Polygon { rings } => rings.iter().flatten().copied().collect(),
        ZoneShape::Line { points, .. } => points.clone(),
        ZoneShape::Circle { center, .. } => vec![*center],
    }
}

/// A circle or a zone's bounding box can overlap the bounds with every
/// vertex outside; only those wholly apart are refused.
fn shape_overlaps_bounds(zone: &Zone, b: &Bounds) -> bool {
    let pts = points_of(zone);
    let (mut s, mut w, mut n, mut e) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in &pts {
        s = s.min(p.lat);
        n = n.max(p.lat);
        w = w.min(p.lon);
        e = e.max(p.lon);
    }
    if let ZoneShape::Circle { radius_m, .. } = zone.shape {
        let dlat = radius_m / 111_000.0;
        let dlon = dlat / s.to_radians().cos().max(0.01);
        s -= dlat;
        n += dlat;
        w -= dlon;
        e += dlon;
    }
    s <= b.north && n >= b.south && w <= b.east && e >= b.west
}

fn check_shape(shape: &ZoneShape) -> Result<(), String> {
    match shape {
        ZoneShape::Polygon { rings } => {
            if rings.is_empty() {
                return Err("an empty polygon".into());
            }
            for (r, ring) in rings.iter().enumerate() {
                let ring = open_ring(ring);
                let what = if r == 0 {
                    "the outline".to_string()
                } else {
                    format!("hole {r}")
                };
                if ring.len() < 3 {
                    return Err(format!("{what} needs at least 3 distinct points"));
                }
                if let Some((i, j)) = self_intersection(&ring) {
                    return Err(format!("{what} crosses itself (edges {i} and {j})"));
                }
                if area(&ring).abs() < 1e-12 {
                    return Err(format!("{what} has no area (its points are in a line)"));
                }
            }
            Ok(())
        }
        ZoneShape::Line { points, .. } => {
            let distinct = points.windows(2).any(|w| w[0] != w[1]);
            if points.len() < 2 || !distinct {
                return Err("a line needs at least 2 distinct points".into());
            }
            Ok(())
        }
        ZoneShape::Circle { .. } => Ok(()),
    }
}

/// The ring without a closing point and without repeated neighbours.
fn open_ring(ring: &[LatLon]) -> Vec<LatLon> {
    let mut out: Vec<LatLon> = Vec::with_capacity(ring.len());
    for p in ring {
        if out.last() != Some(p) {
            out.push(*p);
        }
    }
    if out.len() > 1 && out.first() == out.last() {
        out.pop();
    }
    out
}

/// Shoelace area in degree units (only its sign and zero-ness matter).
fn area(ring: &[LatLon]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|i| {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            a.lon * b.lat - b.lon * a.lat
        })
        .sum::<f64>()
        / 2.0
}

/// The first pair of non-adjacent edges that touch or cross.
fn self_intersection(ring: &[LatLon]) -> Option<(usize, usize)> {
    let n = ring.len();
    let edge = |i: usize| (ring[i], ring[(i + 1) % n]);
    for i in 0..n {
        for j in (i + 1)..n {
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            if adjacent {
                continue;
            }
            let (a, b) = edge(i);
            let (c, d) = edge(j);
            if segments_touch(a, b, c, d) {
                return Some((i, j));
            }
        }
    }
    None
}

fn orient(a: LatLon, b: LatLon, c: LatLon) -> f64 {
    (b.lon - a.lon) * (c.lat - a.lat) - (b.lat - a.lat) * (c.lon - a.lon)
}

fn on_segment(a: LatLon, b: LatLon, p: LatLon) -> bool {
    p.lon >= a.lon.min(b.lon)
        && p.lon <= a.lon.max(b.lon)
        && p.lat >= a.lat.min(b.lat)
        && p.lat <= a.lat.max(b.lat)
}

fn segments_touch(a: LatLon, b: LatLon, c: LatLon, d: LatLon) -> bool {
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on_segment(c, d, a))
        || (d2 == 0.0 && on_segment(c, d, b))
        || (d3 == 0.0 && on_segment(a, b, c))
        || (d4 == 0.0 && on_segment(a, b, d))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ll(lat: f64, lon: f64) -> LatLon {
        LatLon::new(lat, lon)
    }

    fn bounds() -> Bounds {
        Bounds {
            south: 39.78,
            west: -119.99,
            north: 39.81,
            east: -119.95,
        }
    }

    fn polygon(name: &str, pts: &[(f64, f64)]) -> Zone {
        Zone {
            name: name.into(),
            margin_m: 5.0,
            shape: ZoneShape::Polygon {
                rings: vec![pts.iter().map(|&(a, b)| ll(a, b)).collect()],
            },
        }
    }

    #[test]
    fn a_good_square_passes() {
        let z = polygon(
            "square",
            &[
                (39.79, -119.97),
                (39.79, -119.96),
                (39.80, -119.96),
                (39.80, -119.97),
            ],
        );
        let (p, w) = check_zones(&[z], &bounds());
        assert!(p.is_empty() && w.is_empty(), "{p:?} {w:?}");
    }

    #[test]
    fn every_bad_zone_is_named_with_its_problem() {
        let zones = vec![
            polygon(
                "bowtie",
                &[
                    (39.79, -119.97),
                    (39.80, -119.96),
                    (39.79, -119.96),
                    (39.80, -119.97),
                ],
            ),
            polygon(
                "flat",
                &[(39.79, -119.97), (39.795, -119.965), (39.80, -119.96)],
            ),
            polygon(
                "far away",
                &[(40.5, -119.0), (40.5, -118.9), (40.6, -118.9)],
            ),
            Zone {
                name: "dot".into(),
                margin_m: 0.0,
                shape: ZoneShape::Line {
                    points: vec![ll(39.79, -119.97); 2],
                    width_m: 5.0,
                },
            },
            polygon("nowhere", &[(95.0, 0.0), (96.0, 0.0), (96.0, 1.0)]),
            polygon(
                "fine",
                &[(39.79, -119.97), (39.79, -119.96), (39.80, -119.96)],
            ),
        ];
        let (p, _) = check_zones(&zones, &bounds());
        let named: Vec<(usize, &str)> = p.iter().map(|z| (z.index, z.name.as_str())).collect();
        assert_eq!(
            named,
            vec![
                (0, "bowtie"),
                (1, "flat"),
                (2, "far away"),
                (3, "dot"),
                (4, "nowhere")
            ]
        );
        assert!(p[0].message.contains("crosses itself"), "{}", p[0].message);
        assert!(p[1].message.contains("no area"));
        assert!(p[2].message.contains("outside the map"));
        assert!(p[4].message.contains("out of range"));
    }

    #[test]
    fn a_zone_reaching_past_the_edge_is_a_warning() {
        let z = polygon(
            "edge",
            &[(39.805, -119.96), (39.805, -119.94), (39.815, -119.94)],
        );
        let (p, w) = check_zones(&[z], &bounds());
        assert!(p.is_empty(), "{p:?}");
        assert_eq!(w.len(), 1);
    }
}
