// timeline.js: the replay bar (#replay-bar in index.html): which run is
// replayed and a way back to live, play/pause, speed (1x to 100x), a range
// input over the run's mission time that scrubs both ways, markers on it
// at behaviour changes, pickups, E-STOPs and errors (a click jumps there),
// and download links for the run's files and exports. It only shows and
// reports; replay.js keeps the clock. Text from the run reaches the page
// as textContent only.

import { apiUrl } from "../shared/api.js";

const $ = (id) => document.getElementById(id);
export const FILES = ["log.jsonl", "summary.json", "run.mcap", "track.gpx", "track.kml", "telemetry.csv"];
const SYMBOL = { behavior: "B", pickup: "P", estop: "!", error: "×" };
/** A marker's width and a lane's height, px (console.css sizes them). */
const MARKER_PX = 18;
const LANE_PX = 18;

/** Where the timeline deserves a marker, from the run log: [{t, kind, label, event}]. */
export function findMarkers(log) {
  const marks = [];
  for (const r of log) {
    const t = Number(r.t);
    if (!Number.isFinite(t)) continue;
    if (r.event === "behavior_changed") marks.push({ t, kind: "behavior", event: r.event, label: `behaviour ${r.from ?? "—"} → ${r.to}` });
    else if (r.event === "cansat_acquired") marks.push({ t, kind: "pickup", event: r.event, label: `CanSat acquired (${r.reason ?? ""})` });
    else if (r.component === "arm_pickup" && r.from === "IDLE") marks.push({ t, kind: "pickup", event: "pickup_attempt", label: "pickup attempt" });
    else if (r.event === "estop_latched") marks.push({ t, kind: "estop", event: r.event, label: "E-STOP latched" });
    if (r.level === "error") marks.push({ t, kind: "error", event: r.event ?? "", label: `error: ${r.component}: ${r.msg}` });
  }
  return marks.sort((a, b) => a.t - b.t);
}

export class Timeline {
  /** Handlers: onPlay(bool), onSpeed(x), onSeek(t), onBack(). */
  constructor({ onPlay, onSpeed, onSeek, onBack }) {
    this.end = 0;
    this.playing = false;
    $("replay-play").addEventListener("click", () => onPlay(!this.playing));
    $("replay-speed").addEventListener("change", (ev) => onSpeed(Number(ev.target.value)));
    $("replay-slider").addEventListener("input", (ev) => onSeek(Number(ev.target.value)));
    $("replay-back").addEventListener("click", () => onBack());
    this.onSeek = onSeek;
    window.addEventListener("resize", () => {
      if (!$("replay-bar").hidden) this.drawMarkers();
    });
  }

  /** Shows the bar for run `id`, loading. */
  open(id) {
    const bar = $("replay-bar");
    bar.hidden = false;
    bar.dataset.ready = "false";
    bar.dataset.run = id;
    $("replay-run").textContent = id;
    $("replay-markers").replaceChildren();
    this.downloads(id);
    this.status("loading…");
  }

  close() {
    const bar = $("replay-bar");
    bar.hidden = true;
    bar.dataset.ready = "false";
    bar.dataset.run = "";
    this.setPlaying(false);
  }

  status(text) {
    $("replay-status").textContent = text;
  }

  /** The run is loaded: its length and its markers. */
  ready(end, markers) {
    this.end = end;
    const slider = $("replay-slider");
    slider.min = "0";
    slider.max = String(end);
    slider.step = "0.1";
    this.markers = markers;
    this.drawMarkers();
    $("replay-bar").dataset.ready = "true";
  }

  /**
   * Markers closer than a marker's width go on separate lanes (a pickup
   * and the behaviour change it causes are a tenth of a second apart), so
   * each can be seen and clicked.
   */
  drawMarkers() {
    const box = $("replay-markers");
    const width = box.clientWidth || 800;
    const lanes = [];
    const buttons = (this.markers ?? []).map((m) => {
      const b = this.marker(m);
      const x = (width * m.t) / (this.end || 1);
      let lane = lanes.findIndex((last) => x - last >= MARKER_PX);
      if (lane < 0) lane = lanes.push(x) - 1;
      lanes[lane] = x;
      b.style.top = `${lane * LANE_PX}px`;
      return b;
    });
    box.style.height = `${Math.max(1, lanes.length) * LANE_PX}px`;
    box.replaceChildren(...buttons);
  }

  marker(m) {
    const b = document.createElement("button");
    b.type = "button";
    b.className = `marker ${m.kind}`;
    b.dataset.kind = m.kind;
    b.dataset.event = m.event;
    b.dataset.t = String(m.t);
    b.style.left = `${(100 * m.t) / (this.end || 1)}%`;
    b.title = `${m.t.toFixed(1)} s: ${m.label}`;
    b.textContent = SYMBOL[m.kind] ?? "|";
    b.addEventListener("click", () => this.onSeek(m.t));
    return b;
  }

  downloads(id) {
    const links = FILES.map((f) => {
      const a = document.createElement("a");
      a.href = apiUrl(`runs/${encodeURIComponent(id)}/${f}`);
      a.download = `${id}.${f}`;
      a.textContent = f;
      a.dataset.testid = `replay-download-${f}`;
      return a;
    });
    $("replay-downloads").replaceChildren(...links);
  }

  /** The clock moved: slider and time. `shown` is the snapshot drawn. */
  setTime(t, shown) {
    $("replay-slider").value = String(t);
    $("replay-time").textContent = `${t.toFixed(1)} / ${this.end.toFixed(1)} s`;
    const bar = $("replay-bar");
    bar.dataset.t = t.toFixed(2);
    bar.dataset.shownT = shown ? String(shown.t) : "";
  }

  setPlaying(on) {
    this.playing = on;
    $("replay-play").textContent = on ? "Pause" : "Play";
    $("replay-bar").dataset.playing = String(on);
  }

  setSpeed(x) {
    $("replay-speed").value = String(x);
  }
}
