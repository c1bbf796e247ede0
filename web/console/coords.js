// coords.js: positions as a field team reads them: decimal degrees or
// degrees and decimal minutes (what a handheld GPS shows), UTM with its
// zone, and the distance and initial bearing between two points on the
// WGS84 sphere approximation (haversine; well under 0.5% at field scale).

import { toUtm } from "../shared/utm.js";

const R_EARTH_M = 6371008.8;
const DEG = Math.PI / 180;
const BANDS = "CDEFGHJKLMNPQRSTUVWX";

/** The standard UTM zone and latitude band of a point (no Norway/Svalbard exceptions). */
export function utmZoneOf(lat, lon) {
  const zone = Math.min(60, Math.floor((lon + 180) / 6) + 1);
  const letter = BANDS[Math.max(0, Math.min(BANDS.length - 1, Math.floor((lat + 80) / 8)))];
  return { zone, letter };
}

/** "11S 265432 E 4408123 N" (whole metres). */
export function formatUtm(lat, lon) {
  const { zone, letter } = utmZoneOf(lat, lon);
  const u = toUtm(lat, lon, zone, letter);
  return `${zone}${letter} ${Math.round(u.easting)} E ${Math.round(u.northing)} N`;
}

function dm(value, pos, neg) {
  const hemi = value < 0 ? neg : pos;
  const abs = Math.abs(value);
  let deg = Math.floor(abs);
  let min = (abs - deg) * 60;
  if (Number(min.toFixed(4)) >= 60) {
    deg += 1;
    min = 0;
  }
  return `${deg}° ${min.toFixed(4).padStart(7, "0")}′ ${hemi}`;
}

/** lat/lon as "dd" (39.790500, -119.973000) or "dm" (39° 47.4300′ N, 119° 58.3800′ W). */
export function formatLatLon(lat, lon, format = "dd") {
  if (!Number.isFinite(lat) || !Number.isFinite(lon)) return "—";
  if (format === "dm") return `${dm(lat, "N", "S")}, ${dm(lon, "E", "W")}`;
  return `${lat.toFixed(6)}, ${lon.toFixed(6)}`;
}

/** Great-circle distance in metres between [lat, lon] pairs. */
export function distanceM(a, b) {
  const p1 = a[0] * DEG;
  const p2 = b[0] * DEG;
  const dp = p2 - p1;
  const dl = (b[1] - a[1]) * DEG;
  const h = Math.sin(dp / 2) ** 2 + Math.cos(p1) * Math.cos(p2) * Math.sin(dl / 2) ** 2;
  return 2 * R_EARTH_M * Math.asin(Math.min(1, Math.sqrt(h)));
}

/** Initial compass bearing from a to b, degrees 0-360 (0 = north, clockwise). */
export function bearingDeg(a, b) {
  const p1 = a[0] * DEG;
  const p2 = b[0] * DEG;
  const dl = (b[1] - a[1]) * DEG;
  const y = Math.sin(dl) * Math.cos(p2);
  const x = Math.cos(p1) * Math.sin(p2) - Math.sin(p1) * Math.cos(p2) * Math.cos(dl);
  return ((Math.atan2(y, x) / DEG) + 360) % 360;
}

/** "123.4 m" below a kilometre, "1.23 km" above. */
export function formatDistance(m) {
  if (!Number.isFinite(m)) return "—";
  return m < 1000 ? `${m.toFixed(1)} m` : `${(m / 1000).toFixed(2)} km`;
}

/** Metres along a polyline of [lat, lon] from `from` to its end, starting at the nearest vertex at or after index `k`. */
export function lengthAlong(from, path, k = 0) {
  if (!from || path.length === 0) return null;
  let total = distanceM(from, path[Math.min(k, path.length - 1)]);
  for (let i = Math.max(0, k); i + 1 < path.length; i += 1) total += distanceM(path[i], path[i + 1]);
  return total;
}
