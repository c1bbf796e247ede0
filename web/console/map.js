// map.js: the mission map. No tile server (the field has no internet): the
// team's offline imagery if any (imagery.js), graticule and scale bar, the active map file's no-go
// zones and blocked cells, and the live picture — rover (arrow rotated to
// its compass bearing) and trail, planned path and current waypoint, beacon
// estimate and its history, the flag, and in simulation the true CanSat.
// The rover's position is mirrored on #map as data-rover-lat/-lon for tests,
// the trail's size and first point as data-trail-points/-first. The live
// feed and a replay draw through the same track() and update().

import { addGraticule } from "../shared/graticule.js";
import { mapFileLayers } from "../shared/mapfile.js";
import { MeasureTool } from "./measure.js";
import { Imagery } from "../shared/imagery.js";
import { checkLabel, textSpan } from "../shared/text.js";

const TRAIL_MIN_STEP_M = 2;
const TRAIL_MAX = 20000;
const BEACON_HISTORY_MAX = 600;
const BEACON_MIN_STEP_M = 2;
/** waypoint_attract passes an intermediate waypoint within this (its default). */
const WAYPOINT_REACHED_M = 10;

const ARROW_SVG = `<svg viewBox="-12 -12 24 24" width="28" height="28" aria-hidden="true">
<path d="M0,-11 L8,9 L0,4 L-8,9 Z" fill="#1565c0" stroke="#fff" stroke-width="1.5"/></svg>`;

function divIcon(cls, html, size) {
  return L.divIcon({ className: cls, html, iconSize: [size, size], iconAnchor: [size / 2, size / 2] });
}

/** Index of the path vertex being steered for (approximate; see report). */
function currentWaypoint(map, path, rover) {
  if (path.length < 2) return path.length - 1;
  const here = L.latLng(rover);
  let best = 0;
  let bestD = Infinity;
  // Nearest segment, measured in screen-independent metres via projection.
  const p = map.options.crs.project(here);
  for (let i = 0; i + 1 < path.length; i += 1) {
    const a = map.options.crs.project(L.latLng(path[i]));
    const b = map.options.crs.project(L.latLng(path[i + 1]));
    const d = L.LineUtil.pointToSegmentDistance(p, a, b);
    if (d < bestD) {
      bestD = d;
      best = i + 1;
    }
  }
  while (best + 1 < path.length && here.distanceTo(path[best]) <= WAYPOINT_REACHED_M) best += 1;
  return best;
}

export class MissionMap {
  constructor(el) {
    this.el = el;
    this.map = L.map(el, { zoomControl: true, minZoom: 3, maxZoom: 22, attributionControl: false, preferCanvas: false })
      .setView([39.7905, -119.973], 15);
    this.canvas = L.canvas({ padding: 0.5 });
    L.control.scale({ metric: true, imperial: false, maxWidth: 160 }).addTo(this.map);
    addGraticule(this.map);

    this.mapLayers = L.layerGroup().addTo(this.map);
    this.trail = L.polyline([], { color: "#1565c0", weight: 2, opacity: 0.7, interactive: false });
    this.path = L.polyline([], { color: "#2e7d32", weight: 3, dashArray: "6 6", interactive: false });
    this.waypoint = L.circleMarker([0, 0], { radius: 7, color: "#2e7d32", weight: 2, fillOpacity: 0.2 })
      .bindTooltip("current waypoint");
    this.beaconHistory = L.layerGroup();
    this.beacon = L.circleMarker([0, 0], { radius: 8, color: "#e65100", weight: 3, fillColor: "#ff9800", fillOpacity: 0.6 })
      .bindTooltip("");
    this.flag = L.marker([0, 0], { icon: divIcon("flag-icon", '<span data-testid="flag">⚑</span>', 24), keyboard: false })
      .bindTooltip("flag");
    this.cansatTruth = L.marker([0, 0], { icon: divIcon("cansat-truth", '<span id="cansat-truth"></span>', 16), keyboard: false })
      .bindTooltip("CanSat, true position (simulation)");
    this.roverTruth = L.circleMarker([0, 0], { radius: 3, color: "#555", weight: 1, fillOpacity: 0.8, interactive: false });
    this.rover = L.marker([0, 0], {
      icon: divIcon("rover-icon", `<div id="rover-marker" class="rover-arrow">${ARROW_SVG}</div>`, 28),
      keyboard: false,
      zIndexOffset: 1000,
    }).bindTooltip("rover (estimate)");

    this.overlays = {
      zones: { label: "no-go zones", layer: L.layerGroup().addTo(this.map), on: true },
      cells: { label: "blocked cells", layer: L.layerGroup().addTo(this.map), on: true },
      path: { label: "planned path", layer: L.layerGroup([this.path]).addTo(this.map), on: true },
      trail: { label: "rover trail", layer: L.layerGroup([this.trail]).addTo(this.map), on: true },
      beacon: { label: "beacon + history", layer: L.layerGroup([this.beaconHistory]).addTo(this.map), on: true },
      truth: { label: "true CanSat (sim)", layer: L.layerGroup(), on: false, simOnly: true },
    };
    this.addToggles();
    this.measure = new MeasureTool(this.map, () => (this.haveRover ? [this.rover.getLatLng().lat, this.rover.getLatLng().lng] : null));

    this.trailPts = [];
    this.trailDirty = false;
    this.lastTrail = null;
    this.lastBeacon = null;
    this.flagPos = null;
    this.haveRover = false;
    this.fitted = false;
    this.follow = false;
    this.loadedMap = null;
  }

  addToggles() {
    const self = this;
    const Toggles = L.Control.extend({
      onAdd() {
        const box = L.DomUtil.create("div", "leaflet-bar map-toggles");
        box.id = "map-toggles";
        L.DomEvent.disableClickPropagation(box);
        // Folded on a phone so the map stays visible; a tap opens it.
        const head = L.DomUtil.create("button", "toggles-head", box);
        head.id = "map-toggles-head";
        head.type = "button";
        head.textContent = "layers";
        head.setAttribute("aria-expanded", "true");
        const setOpen = (open) => {
          box.classList.toggle("collapsed", !open);
          head.setAttribute("aria-expanded", String(open));
        };
        head.addEventListener("click", () => setOpen(box.classList.contains("collapsed")));
        const phone = window.matchMedia("(max-width: 700px)");
        setOpen(!phone.matches);
        phone.addEventListener("change", () => setOpen(!phone.matches));
        for (const [key, o] of Object.entries(self.overlays)) {
          const lab = checkLabel(o.label, { id: `toggle-${key}`, checked: o.on }, o.simOnly ? "sim-only" : "");
          box.append(lab);
          lab.querySelector("input").addEventListener("change", (ev) => self.setOverlay(key, ev.target.checked));
          if (o.simOnly) lab.hidden = true;
        }
        const f = checkLabel("follow rover", { id: "toggle-follow" });
        box.append(f);
        f.querySelector("input").addEventListener("change", (ev) => { self.follow = ev.target.checked; });
        const fit = L.DomUtil.create("button", "", box);
        fit.id = "map-fit";
        fit.textContent = "fit map";
        fit.addEventListener("click", () => self.fit());
        self.imagery = new Imagery(self.map, box);
        self.imagery.refresh();
        return box;
      },
    });
    new Toggles({ position: "topright" }).addTo(this.map);
  }

  setOverlay(key, on) {
    const o = this.overlays[key];
    o.on = on;
    if (on) o.layer.addTo(this.map);
    else o.layer.remove();
  }

  fit() {
    this.map.invalidateSize();
    if (this.bounds) this.map.fitBounds(this.bounds, { padding: [10, 10] });
    else if (this.haveRover) this.map.setView(this.rover.getLatLng(), 16);
  }

  /** Centres the map on [lat, lon], zooming in if far out. */
  centreOn(p) {
    this.follow = false;
    const f = document.getElementById("toggle-follow");
    if (f) f.checked = false;
    this.map.setView(p, Math.max(this.map.getZoom(), 17));
  }

  /** Draws a map file (GET /api/maps/{name}). */
  showMapFile(m) {
    const layers = mapFileLayers(m, this.canvas);
    this.overlays.zones.layer.clearLayers().addLayer(layers.zones);
    this.overlays.cells.layer.clearLayers().addLayer(layers.cells)
      .addLayer(L.rectangle(layers.bounds, { color: "#8a8170", weight: 1, dashArray: "2 4", fill: false, interactive: false }));
    this.el.dataset.blockedCells = String(layers.blockedCount);
    this.el.dataset.mapName = m.name;
    this.bounds = layers.bounds;
    if (!this.fitted) {
      this.fitted = true;
      this.fit();
    }
  }

  /**
   * Adds a snapshot to the trail and the beacon history. Called for every
   * snapshot (live, caught up after a reload, or replayed), while update()
   * draws only the newest: the trail does not depend on how often the
   * page repaints.
   */
  track(t) {
    const r = t.rover;
    if (r && Number.isFinite(r.lat) && Number.isFinite(r.lon)) {
      const pos = L.latLng(r.lat, r.lon);
      if (!this.lastTrail || this.lastTrail.distanceTo(pos) >= TRAIL_MIN_STEP_M) {
        this.trailPts.push(pos);
        this.lastTrail = pos;
        if (this.trailPts.length > TRAIL_MAX) this.trailPts = this.trailPts.filter((_, i) => i % 2 === 0);
        this.trailDirty = true;
      }
    }
    const b = t.beacon;
    if (b && b.lat != null && b.lon != null) {
      const pos = L.latLng(b.lat, b.lon);
      if (!this.lastBeacon || this.lastBeacon.distanceTo(pos) >= BEACON_MIN_STEP_M) {
        this.beaconHistory.addLayer(L.circleMarker(pos, { renderer: this.canvas, radius: 2, color: "#e65100", weight: 1, fillOpacity: 0.5, interactive: false }));
        const layers = this.beaconHistory.getLayers();
        if (layers.length > BEACON_HISTORY_MAX) this.beaconHistory.removeLayer(layers[0]);
        this.lastBeacon = pos;
      }
    }
  }

  /**
   * Hands the trail's points to Leaflet (which redraws the whole line), so
   * once per repaint rather than once per snapshot; its size and first
   * point go on #map for tests.
   */
  drawTrail() {
    this.trailDirty = false;
    this.trail.setLatLngs(this.trailPts);
    const pts = this.trailPts;
    this.el.dataset.trailPoints = String(pts.length);
    this.el.dataset.trailFirst = pts.length ? `${pts[0].lat.toFixed(7)},${pts[0].lng.toFixed(7)}` : "";
  }

  /**
   * Forgets everything drawn from telemetry (trail, beacon history, flag,
   * markers), keeping the map file: a replay scrubbing back, or the view
   * going from a replay back to the live run, redraws from a clean slate.
   */
  reset() {
    this.trailPts = [];
    this.lastTrail = null;
    this.beaconHistory.clearLayers();
    this.lastBeacon = null;
    this.flagPos = null;
    this.flag.remove();
    this.beacon.remove();
    this.cansatTruth.remove();
    this.roverTruth.remove();
    this.pathKey = null;
    this.path.setLatLngs([]);
    this.waypoint.remove();
    this.drawTrail();
  }

  update(t) {
    if (this.trailDirty) this.drawTrail();
    const r = t.rover;
    if (r && Number.isFinite(r.lat) && Number.isFinite(r.lon)) {
      const pos = L.latLng(r.lat, r.lon);
      this.rover.setLatLng(pos);
      if (!this.haveRover) {
        this.rover.addTo(this.map);
        this.haveRover = true;
        if (!this.fitted && !this.bounds) this.map.setView(pos, 16);
      }
      const arrow = this.rover.getElement()?.querySelector(".rover-arrow");
      if (arrow) arrow.style.transform = `rotate(${r.bearing_deg}deg)`;
      this.el.dataset.roverLat = r.lat.toFixed(7);
      this.el.dataset.roverLon = r.lon.toFixed(7);
      this.el.dataset.roverBearing = r.bearing_deg.toFixed(1);
      if (this.follow && !this.map.getBounds().pad(-0.2).contains(pos)) this.map.panTo(pos);
    }

    const path = t.planner?.path ?? [];
    const pathKey = JSON.stringify(path);
    if (pathKey !== this.pathKey) {
      this.pathKey = pathKey;
      this.path.setLatLngs(path);
    }
    // The waypoint steered for comes in telemetry; older servers sent only
    // the path, so fall back to the nearest leg then.
    const wp = t.planner?.waypoint ?? (path.length && r ? path[currentWaypoint(this.map, path, [r.lat, r.lon])] : null);
    if (wp) {
      this.waypoint.setLatLng(wp);
      if (this.overlays.path.on) this.waypoint.addTo(this.overlays.path.layer);
      const i = path.findIndex((p) => p[0] === wp[0] && p[1] === wp[1]);
      this.el.dataset.waypointIndex = String(i);
    } else {
      this.waypoint.remove();
    }
    if (t.flag) this.flagPos = t.flag;
    else if (t.active_behavior === 3 && path.length) this.flagPos = path[path.length - 1];
    if (this.flagPos) this.flag.setLatLng(this.flagPos).addTo(this.map);

    const b = t.beacon;
    if (b && b.lat != null && b.lon != null) {
      const pos = L.latLng(b.lat, b.lon);
      this.beacon.setLatLng(pos).addTo(this.overlays.beacon.layer);
      this.beacon.setTooltipContent(textSpan(`beacon estimate ${b.state}, alt ${b.alt_m?.toFixed(0) ?? "?"} m, age ${b.age_s?.toFixed(1) ?? "?"} s`));
      this.beacon.setStyle({ color: b.state === "GOOD" ? "#e65100" : "#999" });
    }

    const sim = t.sim;
    if (sim) {
      this.el.querySelectorAll(".sim-only").forEach((e) => { e.hidden = false; });
      const truth = this.overlays.truth.layer;
      if (sim.cansat) this.cansatTruth.setLatLng(sim.cansat).addTo(truth);
      if (sim.rover) this.roverTruth.setLatLng(sim.rover).addTo(truth);
      this.cansatTruth.setTooltipContent(textSpan(`CanSat, true position: ${sim.cansat_landed ? "landed" : `${sim.cansat_alt_agl_m.toFixed(0)} m up`}${sim.cansat_in_basket ? ", in the basket" : ""}`));
    }
  }
}
