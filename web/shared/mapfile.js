// mapfile.js: a map file v1 (maps/README.md) as Leaflet layers — the no-go
// zones from its GeoJSON and the blocked cells decoded from its bitset.
// Cells live in the map's UTM frame, so their corners are converted with
// utm.js; that is what makes them line up with the zones (drawn in lat/lon).

import { toLatLon } from "./utm.js";
import { textSpan } from "./text.js";

/** The blocked bitset: bit i of byte i/8, LSB first, i = y*width + x. */
export function decodeBlocked(base64, width, height) {
  const raw = atob(base64);
  const blocked = new Uint8Array(width * height);
  for (let i = 0; i < width * height; i += 1) {
    blocked[i] = (raw.charCodeAt(i >> 3) >> (i & 7)) & 1;
  }
  return blocked;
}

/**
 * Runs of blocked cells along each row: [{y, x0, x1}] with x1 exclusive.
 * One rectangle per run keeps the layer small on big maps.
 */
export function blockedRuns(blocked, width, height) {
  const runs = [];
  for (let y = 0; y < height; y += 1) {
    let x = 0;
    while (x < width) {
      if (!blocked[y * width + x]) {
        x += 1;
        continue;
      }
      const x0 = x;
      while (x < width && blocked[y * width + x]) x += 1;
      runs.push({ y, x0, x1: x });
    }
  }
  return runs;
}

function cellsLayer(m, renderer) {
  const blocked = decodeBlocked(m.blocked, m.width, m.height);
  const { easting: e0, northing: n0 } = m.origin;
  const c = m.cell_m;
  const ll = (e, n) => toLatLon(e, n, m.utm_zone, m.utm_letter);
  const group = L.featureGroup();
  let count = 0;
  for (const run of blockedRuns(blocked, m.width, m.height)) {
    count += run.x1 - run.x0;
    const w = e0 + run.x0 * c;
    const e = e0 + run.x1 * c;
    const s = n0 + run.y * c;
    const n = s + c;
    group.addLayer(L.polygon([ll(w, s), ll(e, s), ll(e, n), ll(w, n)], {
      renderer,
      color: "#a33",
      weight: 0.5,
      fillColor: "#c44",
      fillOpacity: 0.25,
      interactive: false,
    }));
  }
  return { group, count };
}

function zonesLayer(m) {
  const style = { color: "#b00", weight: 2, fillColor: "#e33", fillOpacity: 0.2 };
  return L.geoJSON(m.zones, {
    style: () => style,
    // Circles are Points with a radius; show the radius and the margin.
    pointToLayer: (f, latlng) => {
      const p = f.properties ?? {};
      const g = L.featureGroup([L.circle(latlng, { ...style, radius: p.radius_m ?? 1 })]);
      if (p.margin_m) {
        g.addLayer(L.circle(latlng, { ...style, fill: false, dashArray: "4 4", radius: (p.radius_m ?? 0) + p.margin_m }));
      }
      return g;
    },
    onEachFeature: (f, layer) => {
      const p = f.properties ?? {};
      const extra = p.kind === "line" ? `, width ${p.width_m} m` : p.kind === "circle" ? `, radius ${p.radius_m} m` : "";
      layer.bindTooltip(textSpan(`no-go: ${p.name ?? "?"} (${p.kind}${extra}, margin ${p.margin_m ?? 0} m)`));
    },
  });
}

/** {zones, cells, blockedCount, bounds} for a parsed map file. */
export function mapFileLayers(m, renderer) {
  const cells = cellsLayer(m, renderer);
  const b = m.bounds;
  return {
    zones: zonesLayer(m),
    cells: cells.group,
    blockedCount: cells.count,
    bounds: L.latLngBounds([b.south, b.west], [b.north, b.east]),
  };
}
