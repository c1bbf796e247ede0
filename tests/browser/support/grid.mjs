// grid.mjs: a map file's blocked cells, for checking a planned path from
// node: which cell a lat/lon falls in (the console's UTM formulas, the map
// file's origin and cell size), and whether a path's waypoints, or points
// sampled along its legs, land in given cells.

import { toUtm } from "../../../web/shared/utm.js";
import { decodeBlocked } from "../../../web/shared/mapfile.js";

/** {cellOf(lat, lon) -> {x, y, i, inset} | null, blocked: Uint8Array, file}. */
export function gridOf(file) {
  const blocked = decodeBlocked(file.blocked, file.width, file.height);
  const c = file.cell_m;
  function cellOf(lat, lon) {
    const u = toUtm(lat, lon, file.utm_zone, file.utm_letter);
    const fx = (u.easting - file.origin.easting) / c;
    const fy = (u.northing - file.origin.northing) / c;
    const x = Math.floor(fx);
    const y = Math.floor(fy);
    if (x < 0 || y < 0 || x >= file.width || y >= file.height) return null;
    // Distance (m) from the point to its cell's nearest edge.
    const inset = Math.min(fx - x, x + 1 - fx, fy - y, y + 1 - fy) * c;
    return { x, y, i: y * file.width + x, inset };
  }
  return { cellOf, blocked, file };
}

/** The cells blocked in `b` and not in `a` (same grid), as a Uint8Array mask. */
export function newlyBlocked(a, b) {
  if (a.blocked.length !== b.blocked.length) return b.blocked;
  return b.blocked.map((v, i) => (v && !a.blocked[i] ? 1 : 0));
}

/**
 * Points of `path` ([[lat, lon], ...]) in cells set in `mask`: every
 * waypoint strictly, and samples every `stepM` metres along each leg that
 * are more than `insetM` inside such a cell (a leg may graze a corner the
 * planner's line-of-sight test counts as free).
 */
export function pathHits(grid, mask, path, { stepM = 5, insetM = 3 } = {}) {
  const hits = [];
  path.forEach(([lat, lon], k) => {
    const cell = grid.cellOf(lat, lon);
    if (cell && mask[cell.i]) hits.push({ kind: "waypoint", k, lat, lon, cell: [cell.x, cell.y] });
  });
  for (let k = 0; k + 1 < path.length; k += 1) {
    const [a, b] = [path[k], path[k + 1]];
    const dm = Math.hypot((b[0] - a[0]) * 111000, (b[1] - a[1]) * 111000 * Math.cos((a[0] * Math.PI) / 180));
    const n = Math.max(1, Math.ceil(dm / stepM));
    for (let j = 1; j < n; j += 1) {
      const lat = a[0] + ((b[0] - a[0]) * j) / n;
      const lon = a[1] + ((b[1] - a[1]) * j) / n;
      const cell = grid.cellOf(lat, lon);
      if (cell && mask[cell.i] && cell.inset > insetM) {
        hits.push({ kind: "leg", k, lat, lon, cell: [cell.x, cell.y] });
        break;
      }
    }
  }
  return hits;
}
