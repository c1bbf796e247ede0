// panel.js: the mission panel — mission state, the active abstract
// behaviour, preconditions as chips, each primitive behaviour's output
// (magnitude and weight bars, direction, state), the fused and actuator
// commands, distances, device health, tick overruns (with the slowest tick
// against the period) and the status line (what the rover does and why).

export const BEHAVIOR_NAMES = {
  1: "1 · long game out",
  2: "2 · short game",
  3: "3 · long game home",
};

const $ = (id) => document.getElementById(id);
const fmt = (v, digits = 1, unit = "") => (v == null || !Number.isFinite(v) ? "—" : `${v.toFixed(digits)}${unit}`);

function setText(el, text) {
  if (el.textContent !== text) el.textContent = text;
}

function el(tag, attrs = {}, text = "") {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text) e.textContent = text;
  return e;
}

/** Keeps one child per key, in order, creating missing ones with make(). */
function keyed(container, keys, make) {
  const have = new Map([...container.children].map((c) => [c.dataset.key, c]));
  keys.forEach((key, i) => {
    let child = have.get(key);
    if (!child) {
      child = make(key);
      child.dataset.key = key;
    }
    if (container.children[i] !== child) container.insertBefore(child, container.children[i] ?? null);
    have.delete(key);
  });
  for (const stale of have.values()) stale.remove();
}

function bar(cls) {
  const b = el("div", { class: `bar ${cls}` });
  b.append(el("span", { class: "fill" }), el("span", { class: "num" }));
  return b;
}

function setBar(b, value, scale) {
  const frac = Math.max(0, Math.min(1, Math.abs(value) / (scale || 1)));
  b.querySelector(".fill").style.width = `${(frac * 100).toFixed(1)}%`;
  b.classList.toggle("negative", value < 0);
  setText(b.querySelector(".num"), value.toFixed(2));
}

export function renderPanel(t) {
  const state = $("mission-state");
  // An ended mission says how: "ended: success (completed)".
  const how = t.outcome ? `: ${t.outcome.outcome} (${t.outcome.reason})` : "";
  setText(state, t.mission_state === "ended" ? `ended${how}` : t.mission_state);
  state.dataset.state = t.mission_state;
  state.dataset.outcome = t.outcome?.outcome ?? "";
  const ab = $("active-behavior");
  setText(ab, BEHAVIOR_NAMES[t.active_behavior] ?? "none");
  ab.dataset.behavior = t.active_behavior ?? "";
  setText($("mission-time"), `${t.t.toFixed(1)} s`);

  const pre = $("preconditions");
  const names = Object.keys(t.preconditions ?? {});
  keyed(pre, names, (k) => el("span", { class: "chip", "data-testid": `pre-${k}` }, k));
  for (const chip of pre.children) {
    const on = !!t.preconditions[chip.dataset.key];
    chip.classList.toggle("on", on);
    chip.dataset.on = String(on);
  }

  const tbody = $("behaviors").tBodies[0];
  const behaviors = t.behaviors ?? [];
  const maxWeight = Math.max(1, ...behaviors.map((b) => Math.abs(b.weight)));
  keyed(tbody, behaviors.map((b) => b.name), (name) => {
    const tr = el("tr", { "data-testid": `beh-${name}` });
    const nameTd = el("td", { class: "name" }, name);
    const mag = el("td");
    mag.append(bar("mag"));
    const w = el("td");
    w.append(bar("weight"));
    tr.append(nameTd, mag, w, el("td", { class: "dir" }), el("td", { class: "state" }));
    return tr;
  });
  behaviors.forEach((b, i) => {
    const tr = tbody.children[i];
    tr.classList.toggle("active", b.active);
    setBar(tr.children[1].firstChild, b.magnitude, 1);
    setBar(tr.children[2].firstChild, b.weight, maxWeight);
    setText(tr.children[3], `${b.direction_deg.toFixed(0)}°`);
    setText(tr.children[4], b.state);
  });

  setText($("fused"), `mag ${fmt(t.fused?.magnitude, 2)} dir ${fmt(t.fused?.direction_deg, 0, "°")}`);
  setText($("actuator"), `speed ${fmt(t.actuator?.speed, 2)} turn ${fmt(t.actuator?.turn, 2)}`);
  setText($("rover-speed"), t.rover ? `${fmt(t.rover.speed_mps, 2, " m/s")} bearing ${fmt(t.rover.bearing_deg, 0, "°")}` : "no position");
  // Which heading the rover steers by: the compass (with its offset), or
  // the GPS course while the compass is distrusted (a 2007 failure).
  const hs = $("heading-source");
  const src = t.heading?.source;
  setText(hs, src == null ? "—" : src === "gps_course"
    ? `GPS course (compass distrusted), offset ${fmt(t.heading.compass_offset_deg, 1, "°")}`
    : `compass, offset ${fmt(t.heading.compass_offset_deg, 1, "°")}`);
  hs.dataset.source = src ?? "";
  setText($("to-cansat"), fmt(t.distances?.to_cansat_m, 1, " m"));
  setText($("to-flag"), fmt(t.distances?.to_flag_m, 1, " m"));
  const b = t.beacon ?? {};
  setText($("beacon-state"), `${b.state || "—"}${b.age_s != null ? `, ${b.age_s.toFixed(1)} s old` : ""}${b.alt_m != null ? `, alt ${b.alt_m.toFixed(0)} m` : ""}`);
  setText($("planner-status"), `${t.planner?.status || "—"}${t.planner?.age_s != null ? `, planned ${t.planner.age_s.toFixed(0)} s ago` : ""}, ${t.planner?.path?.length ?? 0} points`);
  setText($("map-name"), t.map ? `${t.map.name} v${t.map.version}` : "no map");
  const over = $("tick-overruns");
  setText(over, String(t.tick_overruns));
  over.classList.toggle("bad", t.tick_overruns > 0);
  // The count alone says nothing: beside it, the slowest tick against the
  // period a tick has at this pace (10 ms at 10x, 100 ms in real time).
  const period = t.tick_period_ms;
  const worst = t.worst_tick_ms;
  setText($("tick-worst"), Number.isFinite(worst) && worst > 0
    ? `worst ${worst.toFixed(1)} ms${Number.isFinite(period) ? ` / ${period.toFixed(1)} ms period` : ""}` : "");
  $("tick-overruns-box").title = Number.isFinite(period)
    ? `A tick overruns when computing it takes longer than its period: ${period.toFixed(1)} ms at this pace `
      + `(tick_hz and --speed). ${t.tick_overruns} so far, the slowest took ${fmt(worst, 1, " ms")}; `
      + `the previous one ${fmt(t.last_tick_ms, 1, " ms")}. Each is in the log as "tick overran its period".`
    : "Running as fast as it can: no period to overrun.";

  const line = $("status-line");
  const status = t.status ?? {};
  setText(line, status.text || "—");
  line.dataset.code = status.code ?? "";

  const devices = $("devices");
  const list = t.devices ?? [];
  keyed(devices, list.map((d) => d.name), (name) => el("li", { "data-testid": `dev-${name}` }));
  list.forEach((d, i) => {
    const li = devices.children[i];
    li.className = `device ${d.status}`;
    li.dataset.status = d.status;
    // Hardware devices carry their link's counters: the share of refused
    // messages over the latest hundred, and the latest refusal on hover.
    const link = d.link;
    const rate = link ? `, ${(link.error_rate * 100).toFixed(0)}% refused` : "";
    setText(li, `${d.name} (${d.kind}) ${d.status}${d.age_s != null ? ` ${d.age_s.toFixed(1)} s` : ""}${rate}${d.error ? `: ${d.error}` : ""}`);
    li.title = [d.error, link?.last_refusal, link ? `${link.good} good, ${link.refused} refused, ${link.timeouts} timeouts, ${link.reopens} reopens` : null]
      .filter(Boolean)
      .join("\n");
  });
}
