// log.js: the live log view. Subscribes over the WebSocket with the chosen
// level and components (none ticked = all); live.js re-sends the
// subscription after a reconnect. Pause holds new lines back (counted)
// instead of scrolling them past; the view keeps the newest MAX_LINES.
// Fields are shown with units (logformat.js); a record with the same
// component, level and message as the line before it is folded into that
// line with a count (×N) and the newest fields.

import { formatFields } from "./logformat.js";
import { checkLabel } from "../shared/text.js";

const MAX_LINES = 1500;
const LEVELS = ["trace", "debug", "info", "warn", "error"];
const KNOWN = ["mission", "controller", "self_config", "robot", "sim", "planner",
  "pose_estimator", "waypoint_tracker", "astar_search_map", "waypoint_attract",
  "sonar_wander", "camera_attract", "arm_pickup"];

const $ = (id) => document.getElementById(id);
const BASE_KEYS = new Set(["t", "wall", "level", "component", "msg", "fields"]);

/** A record's own fields: under "fields", or (as the run log writes them) beside the base keys. */
function fieldsOf(r) {
  const out = { ...(r.fields ?? {}) };
  for (const [k, v] of Object.entries(r)) if (!BASE_KEYS.has(k)) out[k] = v;
  return out;
}

export class LogView {
  constructor(live) {
    this.live = live;
    /** Called after the level or the components change (a replay re-reads its log). */
    this.onFilter = null;
    this.paused = false;
    this.held = [];
    this.components = new Set();
    this.view = $("log-view");
    for (const c of KNOWN) this.addComponent(c);
    $("log-level").addEventListener("change", () => this.subscribe());
    $("log-pause").addEventListener("click", () => this.setPaused(!this.paused));
    $("log-clear").addEventListener("click", () => this.clear());
    this.subscribe();
  }

  addComponent(name) {
    if (this.components.has(name)) return;
    this.components.add(name);
    // A component name comes from the run log: text, never HTML.
    const lab = checkLabel(name, { value: name, "data-testid": `logc-${name}` }, "chip");
    lab.querySelector("input").addEventListener("change", () => {
      lab.classList.toggle("on", lab.querySelector("input").checked);
      this.subscribe();
    });
    $("log-components").append(lab);
  }

  selected() {
    return [...$("log-components").querySelectorAll("input:checked")].map((i) => i.value);
  }

  subscribe() {
    const level = $("log-level").value;
    const components = this.selected();
    this.live.subscribe({ components, level });
    this.filter = { min: LEVELS.indexOf(level), components };
    // Hide lines already shown that the new filter would not have sent.
    for (const line of this.view.children) line.hidden = this.filtered(line);
    this.onFilter?.();
  }

  /**
   * Whether the filter wants record `r`: records read from a run's
   * log.jsonl (a reload catching up, a replay) come unfiltered, and most
   * are debug lines that would push the wanted ones out of MAX_LINES.
   */
  wants(r) {
    const f = this.filter;
    return !f || (LEVELS.indexOf(r.level) >= f.min
      && (f.components.length === 0 || f.components.includes(r.component)));
  }

  /** Empties the view (a replay scrubbing, or back to the live run). */
  clear() {
    this.view.textContent = "";
    this.held = [];
    this.info();
  }

  /** Whether the current filter leaves `line` out: lines sent under the
   * old subscription may still arrive after a change. */
  filtered(line) {
    const f = this.filter;
    if (!f) return false;
    return LEVELS.indexOf(line.dataset.level) < f.min
      || (f.components.length > 0 && !f.components.includes(line.dataset.component));
  }

  setPaused(paused) {
    this.paused = paused;
    const b = $("log-pause");
    b.textContent = paused ? "Resume" : "Pause";
    b.setAttribute("aria-pressed", String(paused));
    if (!paused) {
      const held = this.held;
      this.held = [];
      held.forEach((r) => this.append(r));
    }
    this.info();
  }

  info() {
    $("log-info").textContent = this.paused ? `paused, ${this.held.length} new line(s) held` : "";
  }

  add(record) {
    if (record.component) this.addComponent(record.component);
    if (this.paused) {
      this.held.push(record);
      if (this.held.length > MAX_LINES) this.held.shift();
      this.info();
      return;
    }
    this.append(record);
  }

  append(r) {
    const atBottom = this.view.scrollTop + this.view.clientHeight >= this.view.scrollHeight - 4;
    const line = document.createElement("div");
    line.className = `log-line lvl-${r.level}`;
    line.dataset.level = r.level;
    line.dataset.component = r.component;
    const text = `${Number(r.t ?? 0).toFixed(1).padStart(7)}  ${String(r.level).toUpperCase().padEnd(5)} ${r.component}: ${r.msg}${formatFields(fieldsOf(r))}`;
    const key = `${r.level}\u0000${r.component}\u0000${r.msg}`;
    const prev = this.view.lastElementChild;
    if (prev && prev.dataset.key === key) {
      const count = Number(prev.dataset.count) + 1;
      prev.dataset.count = String(count);
      prev.textContent = `${text}  (×${count})`;
      if (atBottom) this.view.scrollTop = this.view.scrollHeight;
      return;
    }
    line.dataset.key = key;
    line.dataset.count = "1";
    line.textContent = text;
    line.hidden = this.filtered(line);
    this.view.append(line);
    while (this.view.children.length > MAX_LINES) this.view.firstChild.remove();
    if (atBottom) this.view.scrollTop = this.view.scrollHeight;
  }
}
