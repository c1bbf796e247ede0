// active.js: which map the running mission uses, from GET /api/telemetry
// (map.name = the file name, map.title = the map's own name, map.version), polled every couple of seconds: after "make
// this the active map" it shows when the controller has swapped.

import { get } from "./api.js";

const POLL_MS = 2000;
const $ = (id) => document.getElementById(id);

export function watchActiveMap() {
  const el = $("active-map");
  async function poll() {
    try {
      const t = await get("telemetry");
      const m = t.map;
      el.dataset.name = m?.name ?? "";
      el.dataset.version = m?.version != null ? String(m.version) : "";
      el.textContent = m ? `${m.name} v${m.version}` : "none";
      el.title = m?.title ? `maps/${m.name}.json: “${m.title}”, version ${m.version}` : "";
      const n = t.planner?.path?.length;
      $("active-mission").textContent = `${t.mission_state ?? "?"}${n ? `, path of ${n} waypoints` : ""}`;
    } catch (e) {
      el.textContent = e.status === 0 ? "ground station unreachable" : `? (${e.message})`;
    }
    setTimeout(poll, POLL_MS);
  }
  poll();
}
