//! The campaign's report files: `report.json` (the final figures, every
//! run's record and track) and `report.html`, one self-contained page (no
//! external assets: the field has no internet) with the figures, the
//! stop-distance histogram, every run's track drawn over the no-go map in
//! SVG, and the runs listed failures first, each with its seed and the
//! command that reproduces it. Every piece of text from a file or a run
//! goes through `escape`.

use super::stats::{RunRecord, Stats};
use super::RunResult;
use rover::geo::Point;
use rover::planner::{Cell, Map};
use serde::Serialize;
use serde_json::Value;
use std::fmt::Write as _;

/// The page never draws more points than this per track.
const TRACK_POINTS: usize = 400;

/// Escapes text for HTML element content and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// At most `max` points of `path`, evenly picked, first and last kept.
pub fn thin(path: &[Point], max: usize) -> Vec<Point> {
    if path.len() <= max || max < 2 {
        return path.to_vec();
    }
    let step = (path.len() - 1) as f64 / (max - 1) as f64;
    (0..max)
        .map(|i| path[((i as f64 * step).round() as usize).min(path.len() - 1)])
        .collect()
}

#[derive(Debug, Serialize)]
struct JsonRun<'a> {
    #[serde(flatten)]
    record: &'a RunRecord,
    run_id: &'a str,
    /// Easting/northing, m, rounded to 0.1 m, at most `TRACK_POINTS`.
    track: Vec<[f64; 2]>,
}

/// `report.json`: the final line's figures and every run.
pub fn json(final_line: &Value, runs: &[RunResult]) -> Value {
    let runs: Vec<Value> = runs
        .iter()
        .map(|r| {
            let track = thin(&r.track, TRACK_POINTS)
                .iter()
                .map(|p| [(p.x * 10.0).round() / 10.0, (p.y * 10.0).round() / 10.0])
                .collect();
            serde_json::to_value(JsonRun {
                record: &r.record,
                run_id: &r.run_id,
                track,
            })
            .unwrap_or(Value::Null)
        })
        .collect();
    serde_json::json!({ "report": final_line, "runs": runs })
}

/// Order for the runs table: failures (not as expected) first, then by seed.
fn listing_order(runs: &[RunResult]) -> Vec<&RunResult> {
    let mut v: Vec<&RunResult> = runs.iter().collect();
    v.sort_by_key(|r| (r.record.as_expected, r.record.seed));
    v
}

fn fmt_m(d: Option<f64>) -> String {
    d.map_or("-".into(), |d| format!("{d:.1}"))
}

/// The stop-distance histogram: 1 m bins up to 20 m, one bin beyond.
fn histogram_svg(runs: &[RunResult]) -> String {
    const BINS: usize = 21;
    let mut counts = [0usize; BINS];
    for d in runs.iter().filter_map(|r| r.record.stop_distance_to_flag_m) {
        let bin = if d.is_finite() {
            (d.max(0.0) as usize).min(BINS - 1)
        } else {
            BINS - 1
        };
        counts[bin] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(0).max(1);
    let (w, h, pad) = (630.0, 200.0, 30.0);
    let bar_w = (w - 2.0 * pad) / BINS as f64;
    let mut svg = format!(
        r#"<svg class="hist" viewBox="0 0 {w} {h}" width="{w}" height="{h}" role="img" aria-label="stop distance histogram">"#
    );
    for (i, &c) in counts.iter().enumerate() {
        let bh = (h - 2.0 * pad) * c as f64 / top as f64;
        let x = pad + i as f64 * bar_w;
        let y = h - pad - bh;
        let label = if i == BINS - 1 {
            ">=20 m".to_string()
        } else {
            format!("{i}-{} m", i + 1)
        };
        let _ = write!(
            svg,
            r#"<rect x="{x:.1}" y="{y:.1}" width="{:.1}" height="{bh:.1}" class="{}"><title>{}: {c}</title></rect>"#,
            bar_w - 2.0,
            if i >= 5 { "bar far" } else { "bar" },
            escape(&label)
        );
        if c > 0 {
            let _ = write!(
                svg,
                r#"<text x="{:.1}" y="{:.1}" class="count">{c}</text>"#,
                x + bar_w / 2.0 - 1.0,
                y - 3.0
            );
        }
        if i % 5 == 0 || i == BINS - 1 {
            let _ = write!(
                svg,
                r#"<text x="{x:.1}" y="{:.1}" class="axis">{}</text>"#,
                h - pad + 14.0,
                if i == BINS - 1 {
                    "20+".to_string()
                } else {
                    i.to_string()
                }
            );
        }
    }
    let _ = write!(
        svg,
        r#"<line x1="{pad}" y1="{0}" x2="{1}" y2="{0}" class="base"/><line x1="{2:.1}" y1="{pad}" x2="{2:.1}" y2="{0}" class="goal"><title>5 m</title></line></svg>"#,
        h - pad,
        w - pad,
        pad + 5.0 * bar_w
    );
    svg
}

/// Every track over the map: blocked cells grey, successes green, the
/// rest red, the flag a black ring.
fn map_svg(map: Option<&Map>, runs: &[RunResult], flag: Option<Point>) -> String {
    // Extent: the map, grown to hold every track.
    let mut lo = Point::new(f64::INFINITY, f64::INFINITY);
    let mut hi = Point::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    let mut grow = |p: Point| {
        if p.x.is_finite() && p.y.is_finite() {
            lo = Point::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Point::new(hi.x.max(p.x), hi.y.max(p.y));
        }
    };
    if let Some(m) = map {
        grow(m.origin);
        grow(Point::new(
            m.origin.x + m.cell_m * f64::from(m.grid.width()),
            m.origin.y + m.cell_m * f64::from(m.grid.height()),
        ));
    }
    for r in runs {
        r.track.iter().copied().for_each(&mut grow);
    }
    flag.into_iter().for_each(&mut grow);
    if !lo.x.is_finite() {
        return "<p>No tracks.</p>".into();
    }
    let margin = 50.0;
    let (x0, y1) = (lo.x - margin, hi.y + margin);
    let (ew, nh) = (hi.x - lo.x + 2.0 * margin, hi.y - lo.y + 2.0 * margin);
    let width = 900.0;
    let scale = width / ew;
    let height = nh * scale;
    let sx = |p: Point| ((p.x - x0) * scale, (y1 - p.y) * scale);
    let mut svg = format!(
        r#"<svg class="map" viewBox="0 0 {width:.0} {height:.0}" width="{width:.0}" height="{height:.0}" role="img" aria-label="tracks over the map"><rect width="100%" height="100%" class="ground"/>"#
    );
    if let Some(m) = map {
        let (mx, my) = sx(Point::new(
            m.origin.x,
            m.origin.y + m.cell_m * f64::from(m.grid.height()),
        ));
        let _ = write!(
            svg,
            r#"<rect x="{mx:.1}" y="{my:.1}" width="{:.1}" height="{:.1}" class="mapedge"/>"#,
            m.cell_m * f64::from(m.grid.width()) * scale,
            m.cell_m * f64::from(m.grid.height()) * scale
        );
        // Blocked cells, one rectangle per run of cells along a row.
        for y in 0..m.grid.height() {
            let mut x = 0;
            while x < m.grid.width() {
                if !m.grid.is_blocked(Cell { x, y }) {
                    x += 1;
                    continue;
                }
                let start = x;
                while x < m.grid.width() && m.grid.is_blocked(Cell { x, y }) {
                    x += 1;
                }
                let corner = Point::new(
                    m.origin.x + m.cell_m * f64::from(start),
                    m.origin.y + m.cell_m * f64::from(y + 1),
                );
                let (px, py) = sx(corner);
                let _ = write!(
                    svg,
                    r#"<rect x="{px:.1}" y="{py:.1}" width="{:.1}" height="{:.1}" class="blocked"/>"#,
                    m.cell_m * f64::from(x - start) * scale,
                    m.cell_m * scale
                );
            }
        }
    }
    // Successes first, so failures are drawn on top.
    let mut order: Vec<&RunResult> = runs.iter().collect();
    order.sort_by_key(|r| (r.record.success(), r.record.seed));
    order.reverse();
    for r in order {
        let pts = thin(&r.track, TRACK_POINTS);
        if pts.len() < 2 {
            continue;
        }
        let mut d = String::new();
        for (i, p) in pts.iter().enumerate() {
            let (x, y) = sx(*p);
            let _ = write!(d, "{}{x:.1},{y:.1}", if i == 0 { "M" } else { " L" });
        }
        let class = if r.record.success() {
            "track ok"
        } else {
            "track bad"
        };
        let _ = write!(
            svg,
            r#"<path d="{d}" class="{class}"><title>seed {}: {}</title></path>"#,
            r.record.seed,
            escape(&r.record.outcome)
        );
    }
    if let Some(f) = flag {
        let (x, y) = sx(f);
        let _ = write!(
            svg,
            r#"<circle cx="{x:.1}" cy="{y:.1}" r="6" class="flag"><title>flag</title></circle>"#
        );
    }
    svg.push_str("</svg>");
    svg
}

/// The whole page.
pub fn html(
    title: &str,
    final_line: &Value,
    stats: &Stats,
    runs: &[RunResult],
    map: Option<&Map>,
    flag: Option<Point>,
) -> String {
    let mut page = String::new();
    let pct = |r: f64| format!("{:.1}%", 100.0 * r);
    let _ = write!(
        page,
        r#"<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{t}</title>
<style>
body{{font-family:system-ui,sans-serif;margin:1.5em;color:#222;background:#fafafa}}
table{{border-collapse:collapse;font-size:13px}}td,th{{border:1px solid #ccc;padding:2px 6px;text-align:left}}
tr.bad td{{background:#fde8e8}}code{{font-size:12px}}
.ground{{fill:#f3efe4}}.mapedge{{fill:none;stroke:#999;stroke-dasharray:4 3}}.blocked{{fill:#888;opacity:.8}}
.track{{fill:none;stroke-width:1.2}}.ok{{stroke:#2a8a3a;opacity:.35}}.bad{{stroke:#c62828;opacity:.85}}
.flag{{fill:none;stroke:#000;stroke-width:2}}.bar{{fill:#4a78b5}}.far{{fill:#c62828}}
.count,.axis{{font-size:10px}}.base{{stroke:#444}}.goal{{stroke:#c62828;stroke-dasharray:3 3}}
</style></head><body>
<h1>{t}</h1>
"#,
        t = escape(title)
    );
    let sp = &stats.success_possible;
    let _ = write!(
        page,
        "<p><b>Success where possible:</b> {} of {} = {} (95% Wilson {}–{}). <b>All runs:</b> {} of {} succeeded; {} of {} ({}) ended as expected. <b>No-go entries:</b> {}. <b>Stop distance:</b> median {} m, p90 {} m, max {} m over {} runs.</p>",
        sp.k,
        sp.n,
        pct(sp.rate),
        pct(sp.ci95[0]),
        pct(sp.ci95[1]),
        stats.success_all.k,
        stats.success_all.n,
        stats.as_expected.k,
        stats.as_expected.n,
        pct(stats.as_expected.rate),
        stats.no_go_entries,
        fmt_m(stats.stop_distance.median_m),
        fmt_m(stats.stop_distance.p90_m),
        fmt_m(stats.stop_distance.max_m),
        stats.stop_distance.n
    );
    page.push_str("<h2>Outcomes</h2><table><tr><th>outcome/reason</th><th>runs</th></tr>");
    for (k, n) in &stats.reasons {
        let _ = write!(page, "<tr><td>{}</td><td>{n}</td></tr>", escape(k));
    }
    page.push_str("</table><h2>By injected fault</h2><table><tr><th>fault</th><th>runs</th><th>success</th><th>as expected</th></tr>");
    for (k, t) in &stats.faults {
        let _ = write!(
            page,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(k),
            t.runs,
            t.success,
            t.as_expected
        );
    }
    page.push_str("</table><h2>Stop distance to the flag (m)</h2>");
    page.push_str(&histogram_svg(runs));
    page.push_str("<h2>Tracks</h2>");
    page.push_str(&map_svg(map, runs, flag));
    page.push_str("<h2>Runs (not as expected first)</h2><table><tr><th>seed</th><th>fault</th><th>expected</th><th>outcome</th><th>reason</th><th>stop m</th><th>no-go</th><th>mission s</th><th>reproduce</th></tr>");
    for r in listing_order(runs) {
        let rec = &r.record;
        let _ = write!(
            page,
            "<tr class=\"{}\"><td>{}</td><td>{}<br><small>{}</small></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.0}</td><td><code>{}</code></td></tr>",
            if rec.as_expected { "ok" } else { "bad" },
            rec.seed,
            escape(&rec.fault),
            escape(&rec.fault_detail),
            escape(&rec.expected),
            escape(&rec.outcome),
            escape(rec.reason.as_deref().unwrap_or("-")),
            fmt_m(rec.stop_distance_to_flag_m),
            if rec.entered_no_go { "YES" } else { "no" },
            rec.mission_time_s,
            escape(&rec.reproduce)
        );
    }
    page.push_str("</table><h2>Final line</h2><pre>");
    page.push_str(&escape(&final_line.to_string()));
    page.push_str("</pre></body></html>\n");
    page
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::stats::stats;

    fn result(seed: u64, outcome: &str, text: &str) -> RunResult {
        RunResult {
            record: RunRecord {
                seed,
                fault: text.into(),
                fault_detail: text.into(),
                expected: "success".into(),
                expected_reason: None,
                success_possible: true,
                outcome: outcome.into(),
                reason: Some(text.into()),
                as_expected: outcome == "success",
                stop_distance_to_flag_m: Some(seed as f64),
                entered_no_go: false,
                mission_time_s: 100.0,
                distance_travelled_m: 10.0,
                pickup_attempts: 0,
                cansat_in_basket: false,
                wall_time_s: 0.1,
                reproduce: format!("comeback campaign --seed-base {seed} {text}"),
            },
            run_id: "r".into(),
            track: vec![Point::new(0.0, 0.0), Point::new(10.0, 5.0), Point::new(20.0, 0.0)],
            scenario: rover::sim::Scenario::from_toml(
                "name = \"t\"\n[start]\nlat = 39.79\nlon = -119.97\n[flag]\nlat = 39.79\nlon = -119.97\n[cansat]\nrelease_lat = 39.79\nrelease_lon = -119.98\n",
                "mem.toml",
            )
            .expect("scenario"),
        }
    }

    #[test]
    fn user_text_is_escaped_everywhere() {
        assert_eq!(
            escape(r#"<a href="x">&'"#),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;"
        );
        let evil = "<script>alert('x')</script>";
        let runs = vec![result(1, "success", "ok"), result(2, evil, evil)];
        let s = stats(&runs.iter().map(|r| r.record.clone()).collect::<Vec<_>>());
        let line = serde_json::json!({"scenario": evil});
        let page = html(evil, &line, &s, &runs, None, Some(Point::new(5.0, 5.0)));
        assert!(!page.contains("<script"), "raw script tag in the page");
        assert!(page.contains("&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt;"));
        // Self-contained: nothing fetched from elsewhere.
        for external in ["src=", "href=", "@import", "url("] {
            assert!(!page.contains(external), "{external} in the page");
        }
        // The failure is listed before the success.
        let bad = page
            .find("<tr class=\"bad\"><td>2</td>")
            .expect("seed 2 row");
        let ok = page
            .find("<tr class=\"ok\"><td>1</td>")
            .expect("seed 1 row");
        assert!(bad < ok);
        // Both tracks drawn.
        assert_eq!(page.matches("<path d=\"M").count(), 2);
    }

    #[test]
    fn thinning_keeps_ends_and_the_limit() {
        let path: Vec<Point> = (0..1000).map(|i| Point::new(i as f64, 0.0)).collect();
        let t = thin(&path, 400);
        assert_eq!(t.len(), 400);
        assert_eq!(t[0], path[0]);
        assert_eq!(t[399], path[999]);
        assert_eq!(thin(&path[..10], 400).len(), 10);
    }
}
