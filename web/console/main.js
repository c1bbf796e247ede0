// main.js: wires the console together. Checks the token (the server's
// cookie) first: without one, shows how to get in. Then the WebSocket feeds
// telemetry to the map, the panel, the controls and the plots (rendered once
// per animation frame with the newest snapshot), logs to the log view and
// events to the top bar.

import { get, setUnauthorizedHandler } from "./api.js";
import { Live } from "./live.js";
import { MissionMap } from "./map.js";
import { renderPanel } from "./panel.js";
import { setupControls, renderControls } from "./controls.js";
import { LogView } from "./log.js";
import { Plots } from "./plots.js";
import { setupRuns, refreshRuns } from "./runs.js";
import { Positions } from "./positions.js";
import { renderProgress } from "./progress.js";
import { applyRole } from "./role.js";

/** What a viewer's token cannot do (the E-STOP stays for everyone). */
const OPERATOR_ONLY = ["btn-start", "btn-pause", "btn-resume", "btn-abort", "btn-estop-clear"];

const $ = (id) => document.getElementById(id);
const ENDED = (s) => s === "ended";
const RENDER_MS = 200;
const QUIET_MS = 2000;

function needsToken(detail) {
  showConn("no token");
  $("needs-token").hidden = false;
  $("needs-token-detail").textContent = detail ?? "";
  document.body.classList.add("locked");
}

function setupTokenForm() {
  $("token-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    const token = $("token-input").value.trim();
    if (token) location.href = new URL(`./?token=${encodeURIComponent(token)}`, document.baseURI).href;
  });
}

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

function showConn(state) {
  const el = $("conn-state");
  el.textContent = state;
  el.dataset.state = state;
}

async function start() {
  setupTokenForm();
  setUnauthorizedHandler((e) => needsToken(e.message));
  let first;
  try {
    first = await get("telemetry");
  } catch (e) {
    if (e.status === 401) return;
    showConn("offline");
    $("control-status").textContent = e.message;
    // The server may be starting or the link down: try again shortly.
    setTimeout(start, 2000);
    return;
  }
  await applyRole(OPERATOR_ONLY);

  const map = new MissionMap($("map"));
  const plots = new Plots($("plots"));
  const positions = new Positions(map);
  setupControls();
  setupRuns();
  let latest = first;
  let pending = false;
  let mapKey = null;

  async function loadMap(m) {
    const key = `${m.name}@${m.version}`;
    if (key === mapKey) return;
    mapKey = key;
    try {
      map.showMapFile(await findMapFile(m));
    } catch (e) {
      mapKey = null;
      $("control-status").textContent = `map ${m.name}: ${e.message}`;
    }
  }

  function render() {
    pending = false;
    const t = latest;
    renderPanel(t);
    renderControls(t);
    map.update(t);
    positions.update(t);
    renderProgress(t);
    if (t.map) loadMap(t.map);
    live.setExpectTraffic(!ENDED(t.mission_state));
  }

  // At most RENDER_MS apart: telemetry comes at up to 20 Hz, but a field
  // laptop (and the rover's own CPU, when the console runs beside it) has
  // better things to do than repaint the map that often.
  let lastRender = 0;
  function schedule() {
    if (pending) return;
    pending = true;
    const wait = Math.max(0, lastRender + RENDER_MS - performance.now());
    setTimeout(() => {
      lastRender = performance.now();
      render();
    }, wait);
  }

  // The WebSocket sends nothing once the mission thread has ended (and
  // may miss its last frames): ask over HTTP when it has been quiet.
  let lastTelemetry = Date.now();
  setInterval(async () => {
    if (Date.now() - lastTelemetry < QUIET_MS) return;
    try {
      const t = await get("telemetry");
      if (t.t !== latest.t || t.mission_state !== latest.mission_state) {
        latest = t;
        plots.push(t);
        schedule();
      }
    } catch {
      // The connection badge already tells the story.
    }
  }, QUIET_MS);

  const live = new Live({
    onTelemetry: (t) => {
      lastTelemetry = Date.now();
      latest = t;
      plots.push(t);
      schedule();
    },
    onLog: (r) => logView.add(r),
    onEvent: (ev) => {
      const text = `${ev.component ? `${ev.component}: ` : ""}${ev.msg}`;
      $("last-event").textContent = text;
      $("last-event").dataset.level = ev.level ?? "info";
      if (["run_started", "run_ended", "mission_ended"].includes(ev.event)) refreshRuns();
    },
    onState: showConn,
    onAuthCheck: () => get("telemetry").catch(() => {}),
  });
  const logView = new LogView(live);
  plots.push(first);
  render();
  live.connect();
  window.comeback = { map, live, plots, get latest() { return latest; } };
}

start();
