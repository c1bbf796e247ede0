// active.js: which map the running mission uses, from GET /api/telemetry
// (map.name = the file name, map.title = the map's own name, map.version), polled every couple of seconds: after "make
// this the active map" it shows when the controller has swapped. The
// rover's live position and the flag are drawn on the map for reference
// (not editable, not part of the map file).

import { get } from "../shared/api.js";

const POLL_MS = 2000;
const $ = (id) => document.getElementById(id);

function marker(cls, text, tip) {
  const icon = L.divIcon({ className: `live-icon ${cls}`, html: "", iconSize: [22, 22], iconAnchor: [11, 11] });
  // A click on it is a click on the map beneath (bubbling): picking the
  // start on the rover, or drawing over the flag, must not be swallowed
  // by a marker that is only there for reference.
  const m = L.marker([0, 0], { icon, interactive: true, bubblingMouseEvents: true, keyboard: false, pmIgnore: true }).bindTooltip(tip);
  m.on("add", () => { m.getElement().textContent = text; });
  return m;
}

export function watchActiveMap(map) {
  const el = $("active-map");
  const rover = marker("live-rover", "▲", "rover (live)");
  const flag = marker("live-flag", "⚑", "flag");
  const box = $("map");
  async function poll() {
    try {
      const t = await get("telemetry");
      const m = t.map;
      el.dataset.name = m?.name ?? "";
      el.dataset.version = m?.version != null ? String(m.version) : "";
      el.textContent = m ? `${m.name} v${m.version}` : "none";
      el.title = m?.title ? `maps/${m.name}.json: “${m.title}”, version ${m.version}` : "";
      if (map && t.rover && Number.isFinite(t.rover.lat)) {
        rover.setLatLng([t.rover.lat, t.rover.lon]).addTo(map);
        box.dataset.roverLat = t.rover.lat.toFixed(7);
        box.dataset.roverLon = t.rover.lon.toFixed(7);
      }
      if (map && t.flag) {
        flag.setLatLng(t.flag).addTo(map);
        box.dataset.flagLat = String(t.flag[0]);
        box.dataset.flagLon = String(t.flag[1]);
      }
      const n = t.planner?.path?.length;
      $("active-mission").textContent = `${t.mission_state ?? "?"}${n ? `, path of ${n} waypoints` : ""}`;
    } catch (e) {
      el.textContent = e.status === 0 ? "ground station unreachable" : `? (${e.message})`;
    }
    setTimeout(poll, POLL_MS);
  }
  poll();
}
