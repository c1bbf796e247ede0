// estop.js: the one E-STOP every page carries. A page includes it with one
// line (<script type="module" src="shared/estop.js"></script>): it adds its own
// stylesheet, the fixed E-STOP button with its "key: Esc" hint, the Escape
// key, and a banner while the E-STOP is latched (with Clear). The latched
// state comes from telemetry: a page that already has it (the console)
// calls window.comebackEstop.show(t); other pages are polled here.
// E-STOP is open to viewers and operators alike (DESIGN.md).

import { post, get } from "./api.js";

const POLL_MS = 1000;
/** A page that fed telemetry this recently is not polled. */
const FED_MS = 3000;

let lastFed = 0;
let latched = null;

function addStylesheet() {
  const href = new URL("estop.css", import.meta.url).href;
  if ([...document.styleSheets].some((s) => s.href === href)) return;
  const link = document.createElement("link");
  link.rel = "stylesheet";
  link.href = href;
  document.head.append(link);
}

function make(tag, id, cls, text) {
  const e = document.createElement(tag);
  if (id) e.id = id;
  if (cls) e.className = cls;
  if (text) e.textContent = text;
  return e;
}

/** Shows `text` in the note; it fades after a while unless `stays`. */
function say(text, bad = false, stays = false) {
  const el = document.getElementById("estop-note");
  el.textContent = text;
  el.classList.toggle("bad", bad);
  clearTimeout(say.timer);
  if (!stays) say.timer = setTimeout(() => { el.textContent = ""; }, bad ? 8000 : 3000);
}

/** Clearing never restarts motion: the mission stays paused until Resume. */
export const CLEARED = "E-STOP cleared — Resume to drive";

// post() sends the X-Comeback header and a JSON body, which the server
// requires of every change made with the console's cookie.
async function send(path, label, done = `${label}: sent`) {
  try {
    await post(path);
    say(done);
    return true;
  } catch (e) {
    say(`${label} failed: ${e.message}`, true);
    return false;
  }
}

async function clearEstop() {
  if (await send("estop/clear", "clear E-STOP", CLEARED)) {
    document.dispatchEvent(new CustomEvent("comeback:estop-cleared"));
  }
}

/** A page's open live link (the console's WebSocket): returns whether it sent. */
let liveLink = null;

/** The console hands its WebSocket's E-STOP sender here (see trigger). */
export function useLiveLink(sendEstop) {
  liveLink = sendEstop;
}

// The E-STOP goes both ways at once: over the page's open WebSocket, which
// is past the server's connection caps (no crowd of connections can keep a
// new one out), and by POST, which every page has. The latch is the same.
// The note says at once what the live link carried, and then what HTTP did:
// a POST stuck behind a crowd gives up after HTTP_DEADLINE_MS rather than
// leave the operator without an answer.
const HTTP_DEADLINE_MS = 3000;

export async function trigger() {
  const overLink = liveLink?.() === true;
  // Shown until HTTP answers or gives up, however long that takes.
  if (overLink) say("E-STOP sent over the live link; HTTP pending", false, true);
  try {
    await post("estop", undefined, { timeoutMs: HTTP_DEADLINE_MS });
    say(overLink ? "E-STOP: sent (live link and HTTP)" : "E-STOP: sent");
    return true;
  } catch (e) {
    if (overLink) {
      say(`E-STOP sent over the live link; HTTP failed: ${e.message}`, true);
      return true;
    }
    say(`E-STOP failed: ${e.message}`, true);
    return false;
  }
}

/** Shows the latched state from a telemetry snapshot. */
export function show(t) {
  lastFed = Date.now();
  render(!!t?.estop);
}

function render(on) {
  if (on === latched) return;
  latched = on;
  document.getElementById("estop").dataset.latched = String(on);
  document.getElementById("estop-banner").hidden = !on;
  // Clearing is the operator's (a viewer may only press the E-STOP);
  // role.js marks the page's role on <body>.
  document.getElementById("estop-banner-clear").hidden = document.body.dataset.role === "viewer";
  document.body.classList.toggle("estopped", on);
}

function build() {
  if (document.getElementById("estop")) return;
  const button = make("button", "estop", "estop-button");
  button.type = "button";
  button.title = "Emergency stop: latched until cleared (key: Escape)";
  button.append(make("span", "", "estop-label", "E-STOP"), make("span", "estop-hint", "estop-hint", "key: Esc"));
  button.addEventListener("click", trigger);

  const banner = make("div", "estop-banner", "estop-banner");
  banner.setAttribute("role", "alert");
  banner.hidden = true;
  const clear = make("button", "estop-banner-clear", "", "Clear E-STOP");
  clear.type = "button";
  clear.addEventListener("click", clearEstop);
  banner.append(make("b", "", "", "E-STOP LATCHED"), make("span", "", "", " the rover is stopped until it is cleared "), clear);

  const note = make("div", "estop-note", "estop-note");
  note.setAttribute("role", "status");
  document.body.append(banner, button, note);
  document.addEventListener("keydown", (ev) => {
    if (ev.key === "Escape") trigger();
  });
}

async function poll() {
  if (Date.now() - lastFed < FED_MS) return;
  try {
    render(!!(await get("telemetry")).estop);
  } catch {
    // The page's own status says when the ground station is unreachable.
  }
}

function start() {
  addStylesheet();
  build();
  poll();
  setInterval(poll, POLL_MS);
  window.comebackEstop = { show, trigger };
}

if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
else start();
