// where.js: which drawn zone a point falls in, counting its reach (margin,
// half the line width, radius), so the page can say "start is inside zone
// X". A local flat-earth approximation (metres around the point) is plenty
// for a message; the planner's own answer (start_moved) is the authority.

const M_PER_DEG_LAT = 110540;
const M_PER_DEG_LON_EQ = 111320;

function local(lat0) {
  const k = Math.cos((lat0 * Math.PI) / 180) * M_PER_DEG_LON_EQ;
  return (ll) => [ll.lng * k, ll.lat * M_PER_DEG_LAT];
}

function segDist(p, a, b) {
  const dx = b[0] - a[0];
  const dy = b[1] - a[1];
  const len2 = dx * dx + dy * dy;
  const t = len2 ? Math.max(0, Math.min(1, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2)) : 0;
  return Math.hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy);
}

function inRing(p, r) {
  let inside = false;
  for (let i = 0, j = r.length - 1; i < r.length; j = i, i += 1) {
    if ((r[i][1] > p[1]) !== (r[j][1] > p[1])
      && p[0] < ((r[j][0] - r[i][0]) * (p[1] - r[i][1])) / (r[j][1] - r[i][1]) + r[i][0]) inside = !inside;
  }
  return inside;
}

function ringDist(p, r) {
  let d = Infinity;
  for (let i = 0; i < r.length; i += 1) d = Math.min(d, segDist(p, r[i], r[(i + 1) % r.length]));
  return d;
}

/** The name of the first zone layer whose reach covers latlng, or null. */
export function zoneAt(layers, latlng) {
  const xy = local(latlng.lat);
  const p = xy(latlng);
  for (const layer of layers) {
    const z = layer.zone;
    if (z.kind === "circle") {
      const c = xy(layer.getLatLng());
      if (Math.hypot(p[0] - c[0], p[1] - c[1]) <= layer.getRadius() + z.margin_m) return z.name;
    } else if (z.kind === "line") {
      const pts = layer.getLatLngs().flat(Infinity).map(xy);
      for (let i = 0; i + 1 < pts.length; i += 1) {
        if (segDist(p, pts[i], pts[i + 1]) <= z.width_m / 2 + z.margin_m) return z.name;
      }
    } else {
      let rings = layer.getLatLngs();
      if (rings.length && !Array.isArray(rings[0])) rings = [rings];
      if (rings.length && Array.isArray(rings[0][0])) rings = rings[0];
      const all = rings.map((r) => r.map(xy));
      const [outer, ...holes] = all;
      if (!outer) continue;
      const inside = inRing(p, outer) && !holes.some((h) => inRing(p, h));
      if (inside || all.some((r) => ringDist(p, r) <= z.margin_m)) return z.name;
    }
  }
  return null;
}
