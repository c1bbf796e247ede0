// main.js: wires the console together. Checks the token (the server's
// cookie) first: without one, shows how to get in. Then the view (view.js:
// map, panel, plots, log) catches up with the live run so far (catchup.js)
// and the WebSocket feeds it; the mission buttons and the E-STOP state
// always follow the live telemetry. A run chosen in the runs list replays
// in the same view (replay.js) while the live feed stays out of it, until
// "back to live" catches up with the live run again.

import { get, setUnauthorizedHandler } from "../shared/api.js";
import { Live } from "./live.js";
import { MissionMap } from "./map.js";
import { setupControls, renderControls } from "./controls.js";
import { LogView } from "./log.js";
import { Plots } from "./plots.js";
import { setupRuns, refreshRuns } from "./runs.js";
import { Positions } from "./positions.js";
import { applyRole } from "../shared/role.js";
import { MissionView } from "./view.js";
import { CameraView } from "./camera.js";
import { CatchUp } from "./catchup.js";
import { Replay } from "./replay.js";
import { useLiveLink } from "../shared/estop.js";

/** What a viewer's token cannot do (the E-STOP stays for everyone). */
const OPERATOR_ONLY = ["btn-start", "btn-pause", "btn-resume", "btn-abort", "btn-estop-clear"];

const $ = (id) => document.getElementById(id);
const ENDED = (s) => s === "ended";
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
  let latest = first;

  // The mission buttons and the E-STOP's state always follow the live
  // rover, whatever the view shows. Drawn with every snapshot (a few
  // properties), so they are never behind the panel the view draws.
  function drawControls() {
    renderControls(latest);
    live.setExpectTraffic(!ENDED(latest.mission_state));
  }

  // What the live feed brings goes to the view unless a replay has it, or
  // is held while the view catches up with the run so far.
  function fromLive(kind, data) {
    if (replay.active) return;
    if (catchUp.holding) catchUp.hold(kind, data);
    else if (kind === "telemetry") view.telemetry(data);
    else if (kind === "log") view.log(data);
    else view.event(data);
  }
  function onTelemetry(t) {
    lastTelemetry = Date.now();
    latest = t;
    drawControls();
    fromLive("telemetry", t);
  }

  // The WebSocket sends nothing once the mission thread has ended (and
  // may miss its last frames): ask over HTTP when it has been quiet.
  let lastTelemetry = Date.now();
  setInterval(async () => {
    if (Date.now() - lastTelemetry < QUIET_MS) return;
    try {
      const t = await get("telemetry");
      if (t.t !== latest.t || t.mission_state !== latest.mission_state) onTelemetry(t);
    } catch {
      // The connection badge already tells the story.
    }
  }, QUIET_MS);

  const live = new Live({
    onTelemetry,
    onLog: (r) => fromLive("log", r),
    onEvent: (ev) => {
      fromLive("event", ev);
      if (["run_started", "run_ended", "mission_ended"].includes(ev.event)) refreshRuns();
    },
    onState: showConn,
    onAuthCheck: () => get("telemetry").catch(() => {}),
  });
  const logView = new LogView(live);
  const view = new MissionView({ map, plots, positions, logView, camera: new CameraView() });
  const catchUp = new CatchUp(view);

  /** The live run in the view: its history first (a reload keeps the trail). */
  async function showLive() {
    const pending = catchUp.run(latest.t);
    catchUp.hold("telemetry", latest);
    try {
      const n = await pending;
      $("map").dataset.history = String(n);
    } catch (e) {
      $("control-status").textContent = `the run so far: ${e.message}`;
    }
  }

  const replay = new Replay({
    view,
    onBack: () => {
      replay.close();
      document.body.classList.remove("replaying");
      showLive();
    },
  });
  setupRuns({
    replay: (run) => {
      catchUp.cancel();
      document.body.classList.add("replaying");
      replay.open(run);
      window.scrollTo(0, 0);
    },
  });

  drawControls();
  useLiveLink(() => live.sendEstop());
  live.connect();
  window.comeback = { map, live, plots, view, replay, get latest() { return latest; } };
  await showLive();
}

start();
