// zones.js: the no-go zones being drawn, as Leaflet layers that Geoman
// edits, each carrying its map-file properties (maps/README.md: name, kind,
// margin_m, and width_m for lines, radius_m for circles). The order of
// `layers` is the order of the features sent to the server, so a 422's
// zone index points back at the layer.

import { textSpan } from "../shared/text.js";

export const KINDS = ["polygon", "line", "circle"];
export const DEFAULT_MARGIN_M = 10;
export const DEFAULT_LINE_WIDTH_M = 10;

const STYLE = { color: "#b00", weight: 2, fillColor: "#e33", fillOpacity: 0.15 };
const LINE_STYLE = { color: "#b00", weight: 4, opacity: 0.9 };
const ERROR_STYLE = { color: "#f0a000", dashArray: "6 4" };

/** Geoman's shape name -> our kind ("Rectangle" is the map bounds, not a zone). */
export function kindOfShape(shape) {
  return { Polygon: "polygon", Line: "line", Circle: "circle" }[shape] ?? null;
}

function kindOfLayer(layer) {
  if (layer instanceof L.Circle) return "circle";
  if (layer instanceof L.Polygon) return "polygon";
  if (layer instanceof L.Polyline) return "line";
  return null;
}

const round7 = (x) => Math.round(x * 1e7) / 1e7;
const pos = (ll) => [round7(ll.lng), round7(ll.lat)];

function ring(latlngs) {
  const r = latlngs.map(pos);
  if (r.length && (r[0][0] !== r[r.length - 1][0] || r[0][1] !== r[r.length - 1][1])) r.push(r[0]);
  return r;
}

/** The GeoJSON geometry of a zone layer (lon/lat, 7 decimals: about 1 cm). */
function geometryOf(layer, kind) {
  if (kind === "circle") return { type: "Point", coordinates: pos(layer.getLatLng()) };
  if (kind === "line") return { type: "LineString", coordinates: layer.getLatLngs().flat(Infinity).map(pos) };
  // A drawn polygon is [outer, ...holes]; a flat list is a bare outer ring.
  let rings = layer.getLatLngs();
  if (rings.length && !Array.isArray(rings[0])) rings = [rings];
  // Multi-polygons are not a kind we write: keep the first part.
  if (rings.length && Array.isArray(rings[0][0])) rings = rings[0];
  return { type: "Polygon", coordinates: rings.map(ring) };
}

export class ZoneSet {
  /** onChange(reason) runs after every add, remove, edit or property change. */
  constructor(map, onChange) {
    this.map = map;
    this.onChange = onChange;
    this.layers = [];
    this.group = L.featureGroup().addTo(map);
    this.counter = 0;
  }

  /** Adopts a layer (drawn, opened or imported) with its properties. */
  add(layer, props = {}) {
    const kind = props.kind ?? kindOfLayer(layer);
    if (!KINDS.includes(kind)) throw new Error(`not a zone layer (${kind})`);
    this.counter += 1;
    layer.zone = {
      name: props.name ?? `zone ${this.counter}`,
      kind,
      margin_m: Number.isFinite(props.margin_m) ? props.margin_m : DEFAULT_MARGIN_M,
    };
    if (kind === "line") layer.zone.width_m = Number.isFinite(props.width_m) ? props.width_m : DEFAULT_LINE_WIDTH_M;
    layer.zoneId = `z${this.counter}`;
    layer.zoneError = null;
    layer.setStyle(kind === "line" ? LINE_STYLE : STYLE);
    // Every way Geoman changes a layer ends in one of these.
    for (const ev of ["pm:edit", "pm:dragend", "pm:rotateend", "pm:cut"]) {
      layer.on(ev, () => this.changed("edit"));
    }
    if (!this.group.hasLayer(layer)) this.group.addLayer(layer);
    this.layers.push(layer);
    this.tooltip(layer);
    this.changed("add");
    return layer;
  }

  /** Forgets a layer (Geoman removal or the panel's delete button). */
  remove(layer) {
    const i = this.layers.indexOf(layer);
    if (i < 0) return;
    this.layers.splice(i, 1);
    this.group.removeLayer(layer);
    layer.remove();
    this.changed("remove");
  }

  clear() {
    for (const l of this.layers) {
      this.group.removeLayer(l);
      l.remove();
    }
    this.layers = [];
    this.counter = 0;
    this.changed("clear");
  }

  has(layer) {
    return this.layers.includes(layer);
  }

  byId(id) {
    return this.layers.find((l) => l.zoneId === id) ?? null;
  }

  /** Changes one property (name, margin_m, width_m, radius_m) from the panel. */
  setProp(layer, key, value) {
    if (key === "radius_m") {
      layer.setRadius(value);
    } else {
      layer.zone[key] = value;
    }
    this.tooltip(layer);
    this.changed("props");
  }

  tooltip(layer) {
    const z = layer.zone;
    const extra = z.kind === "line" ? `, width ${z.width_m} m` : z.kind === "circle" ? `, radius ${layer.getRadius().toFixed(0)} m` : "";
    const text = `${z.name} (${z.kind}${extra}, margin ${z.margin_m} m)${layer.zoneError ? ` — ${layer.zoneError}` : ""}`;
    // A zone's name is user text: a text node, never HTML.
    if (layer.getTooltip()) layer.setTooltipContent(textSpan(text));
    else layer.bindTooltip(textSpan(text), { sticky: true });
  }

  /** Marks the layers the server refused ([{index, message}]) and clears the rest. */
  setErrors(errors) {
    const byIndex = new Map(errors.map((e) => [e.index, e.message]));
    this.layers.forEach((l, i) => {
      l.zoneError = byIndex.get(i) ?? null;
      const base = l.zone.kind === "line" ? LINE_STYLE : STYLE;
      l.setStyle(l.zoneError ? { ...base, ...ERROR_STYLE } : { ...base, dashArray: null });
      this.tooltip(l);
    });
  }

  feature(layer) {
    const z = layer.zone;
    const properties = { name: z.name, kind: z.kind, margin_m: z.margin_m };
    if (z.kind === "line") properties.width_m = z.width_m;
    if (z.kind === "circle") properties.radius_m = Math.round(layer.getRadius() * 1000) / 1000;
    return { type: "Feature", properties, geometry: geometryOf(layer, z.kind) };
  }

  toFeatureCollection() {
    return { type: "FeatureCollection", features: this.layers.map((l) => this.feature(l)) };
  }

  /** Adds the zones of a FeatureCollection (map file or import). */
  addFeatures(fc) {
    const added = [];
    for (const f of fc?.features ?? []) {
      const layer = layerOfFeature(f);
      if (layer) added.push(this.add(layer, f.properties ?? {}));
    }
    return added;
  }

  changed(reason) {
    this.onChange?.(reason);
  }
}

/** GeoJSON rings repeat the first position at the end; Leaflet's do not. */
function openRing(r) {
  const [a, b] = [r[0], r[r.length - 1]];
  return r.length > 1 && a[0] === b[0] && a[1] === b[1] ? r.slice(0, -1) : r;
}

/** A Leaflet layer for one zone Feature, or null for geometry we do not draw. */
export function layerOfFeature(f) {
  const g = f.geometry ?? {};
  const p = f.properties ?? {};
  const ll = ([lon, lat]) => [lat, lon];
  switch (g.type) {
    case "Polygon":
      return L.polygon(g.coordinates.map((r) => openRing(r).map(ll)));
    case "LineString":
      return L.polyline(g.coordinates.map(ll));
    case "Point":
      return L.circle(ll(g.coordinates), { radius: p.radius_m ?? 10 });
    default:
      return null;
  }
}
