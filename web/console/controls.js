// controls.js: mission commands (start, pause, resume, abort) and the
// latched E-STOP's state in the top bar. The E-STOP button and the Escape
// key are the shared ../shared/estop.js (every page has them); the E-STOP is
// latched in the controller until "Clear E-STOP", and clearing it leaves
// the mission paused until Resume. Abort asks for a second click. Commands
// are only queued
// by the server: the buttons show what telemetry says actually happened.

import { post } from "../shared/api.js";
import { show as showEstop, CLEARED } from "../shared/estop.js";

const $ = (id) => document.getElementById(id);
const ENDED = (s) => s === "ended";

function status(text, bad = false) {
  const el = $("control-status");
  el.textContent = text;
  el.classList.toggle("bad", bad);
  el.dataset.ts = String(Date.now());
  clearTimeout(status.timer);
  status.timer = setTimeout(() => { el.textContent = ""; }, bad ? 8000 : 3000);
}

// Set once an E-STOP clear is accepted, until the mission drives again:
// clearing never restarts motion, the operator must Resume.
let clearedAwaitingResume = false;

async function send(path, label, done = `${label}: sent`) {
  try {
    await post(path);
    status(done);
    return true;
  } catch (e) {
    status(`${label} failed: ${e.message}`, true);
    return false;
  }
}

export function setupControls() {
  for (const action of ["start", "pause", "resume"]) {
    $(`btn-${action}`).addEventListener("click", () => send(`mission/${action}`, action));
  }
  const abort = $("btn-abort");
  let armed = null;
  abort.addEventListener("click", () => {
    if (!armed) {
      abort.textContent = "Confirm abort";
      abort.classList.add("armed");
      armed = setTimeout(() => {
        armed = null;
        abort.textContent = "Abort";
        abort.classList.remove("armed");
      }, 4000);
      return;
    }
    clearTimeout(armed);
    armed = null;
    abort.textContent = "Abort";
    abort.classList.remove("armed");
    send("mission/abort", "abort");
  });
  $("btn-estop-clear").addEventListener("click", async () => {
    if (await send("estop/clear", "clear E-STOP", CLEARED)) clearedAwaitingResume = true;
  });
  // The banner's Clear (../shared/estop.js) says the same and is remembered too.
  document.addEventListener("comeback:estop-cleared", () => {
    clearedAwaitingResume = true;
  });
}

export function renderControls(t) {
  const s = t.mission_state;
  const ended = ENDED(s);
  $("btn-start").disabled = s !== "ready";
  $("btn-pause").disabled = s !== "running";
  $("btn-resume").disabled = s !== "paused" || !!t.estop;
  $("btn-abort").disabled = ended;
  $("btn-estop-clear").disabled = !t.estop || ended;
  const latched = $("estop-state");
  latched.dataset.latched = String(!!t.estop);
  // A frame from before the clear still says running (with the E-STOP on):
  // only driving again, unlatched, ends the reminder.
  if ((s === "running" && !t.estop) || ended) clearedAwaitingResume = false;
  latched.dataset.awaitingResume = String(clearedAwaitingResume);
  latched.textContent = t.estop ? "E-STOP LATCHED" : clearedAwaitingResume ? CLEARED : "E-STOP clear";
  showEstop(t);
}
