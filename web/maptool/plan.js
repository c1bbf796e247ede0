// plan.js: "where would the rover drive?" — pick a start and a goal on the
// map (two clicks, markers draggable afterwards) and ask POST /api/plan for
// the A* path: on the saved map file when the drawing is saved, otherwise on
// the drawing itself (its zones, bounds and cell size, unsaved), so a path
// can be tried before saving. A start or goal inside a zone comes back
// moved to the nearest free cell's centre; that is shown on the map and in
// words.

import { post } from "../shared/api.js";
import { zoneAt } from "./where.js";

const $ = (id) => document.getElementById(id);

function pin(label, cls) {
  return L.divIcon({ className: `plan-pin ${cls}`, html: `<span>${label}</span>`, iconSize: [22, 22], iconAnchor: [11, 11] });
}

const fmt = ([lat, lon]) => `${lat.toFixed(6)}, ${lon.toFixed(6)}`;

export class PathPreview {
  /**
   * savedName() -> the saved map file, or null; isDirty() -> unsaved edits;
   * draft() -> the drawing as /api/maps/preview's body, or a string saying
   * what it lacks; zones: ZoneSet.
   */
  constructor(map, { savedName, isDirty, draft, zones }) {
    this.map = map;
    this.draft = draft;
    this.savedName = savedName;
    this.isDirty = isDirty;
    this.zones = zones;
    this.picking = null; // "start" | "goal" | null
    this.start = null;
    this.goal = null;
    this.layer = L.layerGroup().addTo(map);
    this.path = L.polyline([], { color: "#2e7d32", weight: 3, dashArray: "6 6", interactive: false }).addTo(this.layer);
    this.moved = L.layerGroup().addTo(this.layer);
    map.on("click", (ev) => this.click(ev));
    $("btn-pick").addEventListener("click", () => this.togglePick());
    $("btn-plan").addEventListener("click", () => this.plan());
    $("btn-plan-clear").addEventListener("click", () => this.clear());
  }

  togglePick() {
    this.picking = this.picking ? null : "start";
    this.showPicking();
  }

  showPicking() {
    const b = $("btn-pick");
    b.setAttribute("aria-pressed", String(Boolean(this.picking)));
    b.textContent = this.picking ? `click the ${this.picking} on the map…` : "Pick start & goal";
    this.map.getContainer().classList.toggle("picking", Boolean(this.picking));
  }

  click(ev) {
    // Clicks that Geoman is using to draw are not ours.
    if (!this.picking || this.map.pm.globalDrawModeEnabled()) return;
    this.setPoint(this.picking, ev.latlng);
    this.picking = this.picking === "start" ? "goal" : null;
    this.showPicking();
    if (this.start && this.goal && !this.picking) this.plan();
  }

  setPoint(which, latlng) {
    let m = this[which];
    if (!m) {
      m = L.marker(latlng, { icon: pin(which === "start" ? "S" : "G", `plan-${which}`), draggable: true, pmIgnore: true, keyboard: false })
        .bindTooltip(which)
        .addTo(this.layer);
      m.on("dragend", () => this.plan());
      this[which] = m;
    } else {
      m.setLatLng(latlng);
    }
    $(`plan-${which}`).textContent = fmt([latlng.lat, latlng.lng]);
  }

  clear() {
    for (const w of ["start", "goal"]) {
      this[w]?.remove();
      this[w] = null;
      $(`plan-${w}`).textContent = "—";
    }
    this.path.setLatLngs([]);
    this.moved.clearLayers();
    this.picking = null;
    this.showPicking();
    this.result(null, "");
  }

  /** The panel line under the buttons: which map the plan uses. */
  explain() {
    const name = this.savedName();
    const el = $("plan-which");
    if (name && !this.isDirty()) el.textContent = `Planning on the saved maps/${name}.json (same as the drawing).`;
    else el.textContent = "Planning on the drawing as it is now (unsaved).";
  }

  async plan() {
    this.explain();
    const name = this.savedName();
    if (!this.start || !this.goal) {
      this.result("error", "pick a start and a goal first");
      return;
    }
    let where;
    if (name && !this.isDirty()) {
      where = { map: name };
    } else {
      const draft = this.draft();
      if (typeof draft === "string") {
        this.result("error", `cannot plan on the drawing: ${draft}`);
        return;
      }
      where = { draft };
    }
    const ll = (m) => [m.getLatLng().lat, m.getLatLng().lng];
    const from = ll(this.start);
    const to = ll(this.goal);
    this.result("busy", "planning…");
    let r;
    try {
      r = await post("plan", { ...where, from, to });
    } catch (e) {
      this.path.setLatLngs([]);
      this.moved.clearLayers();
      this.result("error", e.code === "no_path" ? `no path: ${e.message}` : `plan failed: ${e.message}`);
      return;
    }
    // The waypoints start after the start (the rover is already there): draw from it.
    const first = r.start_moved ?? from;
    const wps = r.waypoints ?? [];
    const same = wps.length && Math.abs(wps[0][0] - first[0]) < 1e-7 && Math.abs(wps[0][1] - first[1]) < 1e-7;
    this.path.setLatLngs(same ? wps : [first, ...wps]);
    this.moved.clearLayers();
    const notes = [];
    for (const [which, moved, asked] of [["start", r.start_moved, from], ["goal", r.goal_moved, to]]) {
      if (!moved) continue;
      const zone = zoneAt(this.zones.layers, L.latLng(asked));
      notes.push(zone
        ? `${which} is inside zone “${zone}”; planning from the nearest free cell (${fmt(moved)}).`
        : `${which} is in a blocked cell; planning from the nearest free cell (${fmt(moved)}).`);
      L.polyline([asked, moved], { color: "#6a1b9a", weight: 1, dashArray: "2 4", interactive: false }).addTo(this.moved);
      L.circleMarker(moved, { radius: 5, color: "#6a1b9a", weight: 2, fillOpacity: 0.4 })
        .bindTooltip(`${which}, moved to the nearest free cell`).addTo(this.moved);
    }
    const el = $("plan-length");
    el.dataset.lengthM = String(r.length_m);
    el.dataset.waypoints = String(r.waypoints?.length ?? 0);
    el.textContent = `${r.length_m.toFixed(0)} m (grid path ${r.grid_length_m.toFixed(0)} m), ${r.waypoints.length} waypoints`;
    this.result("ok", notes.join(" "));
  }

  result(state, text) {
    const el = $("plan-status");
    el.dataset.state = state ?? "";
    el.textContent = text;
    if (state !== "ok") {
      $("plan-length").textContent = "—";
      $("plan-length").dataset.lengthM = "";
    }
  }
}
