// view.js: the mission view — map, panel, positions, progress, plots, log,
// camera and the top bar's last event — fed one message at a time. The live feed
// (main.js), a reload catching up with the run so far (catchup.js) and a
// replay (replay.js) all go through these same methods, so a replayed run
// is drawn by exactly the code that draws the live one. Every snapshot
// joins the trail and the plots; the panel and the map's markers are drawn
// with the newest one, at most every RENDER_MS.

import { get } from "../shared/api.js";
import { renderPanel } from "./panel.js";
import { renderProgress } from "./progress.js";

const $ = (id) => document.getElementById(id);
const RENDER_MS = 200;

/**
 * The map file telemetry names. telemetry.map.name is the map's own name
 * ("White Lake, NV") while /api/maps/{name} takes the file's stem
 * ("white_lake"), so look through the list for the file whose name and
 * version match; a plain stem is tried first.
 */
async function findMapFile(m) {
  if (/^[A-Za-z0-9_-]{1,64}$/.test(m.name)) {
    try {
      return await get(`maps/${m.name}`);
    } catch {
      // Fall through to the search below.
    }
  }
  const { maps } = await get("maps");
  let fallback = null;
  for (const entry of maps.filter((e) => e.valid)) {
    const file = await get(`maps/${encodeURIComponent(entry.name)}`);
    if (file.name === m.name && file.version === m.version) return file;
    if (file.name === m.name) fallback = file;
  }
  if (fallback) return fallback;
  throw new Error(`no map file named ${JSON.stringify(m.name)} in /api/maps`);
}

export class MissionView {
  constructor({ map, plots, positions, logView, camera }) {
    this.map = map;
    /** The camera view (camera.js): the live camera, or a replay's frames. */
    this.camera = camera;
    this.plots = plots;
    this.positions = positions;
    this.logView = logView;
    this.latest = null;
    this.mapKey = null;
    this.pending = false;
    this.lastRender = 0;
  }

  /** One telemetry snapshot: into the trail and the plots, drawn soon. */
  telemetry(t) {
    this.latest = t;
    this.map.track(t);
    this.plots.push(t);
    this.schedule();
  }

  /** One run-log record, if the log view's filter wants it. */
  log(r) {
    if (this.logView.wants(r)) this.logView.add(r);
  }

  /** An event (a record with `event`, or any warning or error): the top bar. */
  event(ev) {
    const el = $("last-event");
    el.textContent = `${ev.component ? `${ev.component}: ` : ""}${ev.msg}`;
    el.dataset.level = ev.level ?? "info";
  }

  /** Forgets everything drawn from messages (the map file stays). */
  reset() {
    this.latest = null;
    this.map.reset();
    this.plots.reset();
    this.logView.clear();
    const el = $("last-event");
    el.textContent = "";
    el.dataset.level = "info";
  }

  // At most RENDER_MS apart: telemetry comes at up to 20 Hz, but a field
  // laptop (and the rover's own CPU, when the console runs beside it) has
  // better things to do than repaint the map that often.
  schedule() {
    if (this.pending) return;
    this.pending = true;
    const wait = Math.max(0, this.lastRender + RENDER_MS - performance.now());
    setTimeout(() => {
      this.lastRender = performance.now();
      this.render();
    }, wait);
  }

  /** Draws the newest snapshot now. */
  render() {
    this.pending = false;
    const t = this.latest;
    if (!t) return;
    renderPanel(t);
    this.map.update(t);
    this.positions.update(t);
    renderProgress(t);
    if (t.map) this.loadMap(t.map);
  }

  async loadMap(m) {
    const key = `${m.name}@${m.version}`;
    if (key === this.mapKey) return;
    this.mapKey = key;
    try {
      this.map.showMapFile(await findMapFile(m));
    } catch (e) {
      this.mapKey = null;
      $("control-status").textContent = `map ${m.name}: ${e.message}`;
    }
  }
}
