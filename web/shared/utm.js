// utm.js: UTM <-> WGS84 lat/lon, so the map's blocked cells (defined in UTM
// metres, see maps/README.md) are drawn exactly where the planner has them.
//
// Formulas: J. P. Snyder, "Map Projections — A Working Manual", USGS
// Professional Paper 1395 (1987), transverse Mercator on the ellipsoid:
// forward eqs. 8-9 to 8-15 with the meridian distance 3-21; inverse eqs.
// 8-17 to 8-25 with the footpoint latitude series 3-24 to 3-26. The series
// are good to well under a millimetre inside a 6° zone, far below a 70 m cell.
//
// Check value (docs/design.md): lat 39.6, lon -119.9 <-> zone 11S,
// E 250998.402, N 4387381.318 (tests/browser/mapfile.test.mjs).

const A = 6378137.0; // WGS84 semi-major axis, m
const F = 1 / 298.257223563;
const E2 = F * (2 - F); // first eccentricity squared
const EP2 = E2 / (1 - E2); // second eccentricity squared
const K0 = 0.9996;
const FALSE_EASTING = 500000;
const FALSE_NORTHING_SOUTH = 10000000;
const DEG = Math.PI / 180;

/** Central meridian of a UTM zone, degrees. */
export function centralMeridian(zone) {
  return (zone - 1) * 6 - 180 + 3;
}

/** Letters N..X are the northern hemisphere. */
export function isNorth(letter) {
  return letter.toUpperCase() >= "N";
}

function meridianArc(phi) {
  const e4 = E2 * E2;
  const e6 = e4 * E2;
  return A * ((1 - E2 / 4 - 3 * e4 / 64 - 5 * e6 / 256) * phi
    - (3 * E2 / 8 + 3 * e4 / 32 + 45 * e6 / 1024) * Math.sin(2 * phi)
    + (15 * e4 / 256 + 45 * e6 / 1024) * Math.sin(4 * phi)
    - (35 * e6 / 3072) * Math.sin(6 * phi));
}

/** {easting, northing} of lat/lon (degrees) in the given zone. */
export function toUtm(lat, lon, zone, letter) {
  const phi = lat * DEG;
  const sin = Math.sin(phi);
  const cos = Math.cos(phi);
  const n = A / Math.sqrt(1 - E2 * sin * sin);
  const t = Math.tan(phi) ** 2;
  const c = EP2 * cos * cos;
  const a = (lon - centralMeridian(zone)) * DEG * cos;
  const m = meridianArc(phi);
  const easting = FALSE_EASTING + K0 * n * (a + (1 - t + c) * a ** 3 / 6
    + (5 - 18 * t + t * t + 72 * c - 58 * EP2) * a ** 5 / 120);
  let northing = K0 * (m + n * Math.tan(phi) * (a * a / 2
    + (5 - t + 9 * c + 4 * c * c) * a ** 4 / 24
    + (61 - 58 * t + t * t + 600 * c - 330 * EP2) * a ** 6 / 720));
  if (!isNorth(letter)) northing += FALSE_NORTHING_SOUTH;
  return { easting, northing };
}

/** [lat, lon] (degrees) of a UTM position in the given zone. */
export function toLatLon(easting, northing, zone, letter) {
  const x = easting - FALSE_EASTING;
  const y = isNorth(letter) ? northing : northing - FALSE_NORTHING_SOUTH;
  const e4 = E2 * E2;
  const e6 = e4 * E2;
  const mu = y / K0 / (A * (1 - E2 / 4 - 3 * e4 / 64 - 5 * e6 / 256));
  const e1 = (1 - Math.sqrt(1 - E2)) / (1 + Math.sqrt(1 - E2));
  const phi1 = mu
    + (3 * e1 / 2 - 27 * e1 ** 3 / 32) * Math.sin(2 * mu)
    + (21 * e1 ** 2 / 16 - 55 * e1 ** 4 / 32) * Math.sin(4 * mu)
    + (151 * e1 ** 3 / 96) * Math.sin(6 * mu)
    + (1097 * e1 ** 4 / 512) * Math.sin(8 * mu);
  const sin1 = Math.sin(phi1);
  const cos1 = Math.cos(phi1);
  const c1 = EP2 * cos1 * cos1;
  const t1 = Math.tan(phi1) ** 2;
  const w = 1 - E2 * sin1 * sin1;
  const n1 = A / Math.sqrt(w);
  const r1 = A * (1 - E2) / w ** 1.5;
  const d = x / (n1 * K0);
  const phi = phi1 - (n1 * Math.tan(phi1) / r1) * (d * d / 2
    - (5 + 3 * t1 + 10 * c1 - 4 * c1 * c1 - 9 * EP2) * d ** 4 / 24
    + (61 + 90 * t1 + 298 * c1 + 45 * t1 * t1 - 252 * EP2 - 3 * c1 * c1) * d ** 6 / 720);
  const lambda = (d - (1 + 2 * t1 + c1) * d ** 3 / 6
    + (5 - 2 * c1 + 28 * t1 - 3 * c1 * c1 + 8 * EP2 + 24 * t1 * t1) * d ** 5 / 120) / cos1;
  return [phi / DEG, centralMeridian(zone) + lambda / DEG];
}
