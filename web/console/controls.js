// controls.js: mission commands (start, pause, resume, abort) and the
// latched E-STOP's state in the top bar. The E-STOP button and the Escape
// key are the shared ../estop.js (every page has them); the E-STOP is
// latched in the controller until "Clear E-STOP". Abort asks for a second
// click. Commands are only queued
// by the server: the buttons show what telemetry says actually happened.

import { post } from "./api.js";
import { show as showEstop } from "../estop.js";

const $ = (id) => document.getElementById(id);
const ENDED = (s) => s === "completed" || s.startsWith("ended");

function status(text, bad = false) {
  const el = $("control-status");
  el.textContent = text;
  el.classList.toggle("bad", bad);
  el.dataset.ts = String(Date.now());
  clearTimeout(status.timer);
  status.timer = setTimeout(() => { el.textContent = ""; }, bad ? 8000 : 3000);
}

async function send(path, label) {
  try {
    await post(path);
    status(`${label}: sent`);
  } catch (e) {
    status(`${label} failed: ${e.message}`, true);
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
  $("btn-estop-clear").addEventListener("click", () => send("estop/clear", "clear E-STOP"));
}

export function renderControls(t) {
  const s = t.mission_state;
  const ended = ENDED(s);
  $("btn-start").disabled = s !== "ready";
  $("btn-pause").disabled = s !== "running";
  $("btn-resume").disabled = s !== "paused";
  $("btn-abort").disabled = ended;
  $("btn-estop-clear").disabled = !t.estop || ended;
  const latched = $("estop-state");
  latched.dataset.latched = String(!!t.estop);
  latched.textContent = t.estop ? "E-STOP LATCHED" : "E-STOP clear";
  showEstop(t);
}
