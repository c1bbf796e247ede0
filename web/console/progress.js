// progress.js: mission progress on the panel: the phase timeline (each
// abstract behaviour with the mission time it began and how long it ran),
// the time limit and time left, the distance left along the planned path
// (from the rover through the waypoint it steers for to the path's end)
// and the ETA at the current speed.

import { lengthAlong, formatDistance } from "./coords.js";
import { BEHAVIOR_NAMES } from "./panel.js";

const $ = (id) => document.getElementById(id);
/** Below this speed an ETA means nothing (stopped, dwelling, picking up). */
const MIN_ETA_SPEED_MPS = 0.2;

function setText(el, text) {
  if (el.textContent !== text) el.textContent = text;
}

/** "1 min 05 s", "42 s". */
export function formatDuration(s) {
  if (!Number.isFinite(s)) return "—";
  const whole = Math.max(0, Math.round(s));
  const m = Math.floor(whole / 60);
  const sec = whole % 60;
  return m > 0 ? `${m} min ${String(sec).padStart(2, "0")} s` : `${sec} s`;
}

export function renderProgress(t) {
  const phases = t.phases ?? [];
  const list = $("phase-timeline");
  while (list.children.length > phases.length) list.lastChild.remove();
  phases.forEach((p, i) => {
    let li = list.children[i];
    if (!li) {
      li = document.createElement("li");
      list.append(li);
    }
    const end = i + 1 < phases.length ? phases[i + 1].start_s : t.t;
    const current = i === phases.length - 1 && t.mission_state !== "ended";
    li.dataset.behavior = String(p.behavior);
    li.classList.toggle("current", current);
    setText(li, `${BEHAVIOR_NAMES[p.behavior] ?? p.behavior} from ${p.start_s.toFixed(0)} s, ${formatDuration(end - p.start_s)}${current ? " so far" : ""}`);
  });

  const limit = t.time_limit_s;
  setText($("time-limit"), limit != null ? formatDuration(limit) : "none");
  const left = limit != null ? limit - t.t : null;
  const tl = $("time-left");
  setText(tl, left != null ? formatDuration(left) : "—");
  tl.classList.toggle("warn", left != null && left < 300);

  const path = t.planner?.path ?? [];
  const rover = t.rover && Number.isFinite(t.rover.lat) ? [t.rover.lat, t.rover.lon] : null;
  let k = 0;
  const wp = t.planner?.waypoint;
  if (wp) {
    const i = path.findIndex((p) => p[0] === wp[0] && p[1] === wp[1]);
    if (i >= 0) k = i;
  }
  const along = rover && path.length ? lengthAlong(rover, path, k) : null;
  const pl = $("path-left");
  pl.dataset.m = along != null ? along.toFixed(1) : "";
  setText(pl, along != null ? formatDistance(along) : "no path");
  const speed = t.rover?.speed_mps ?? 0;
  setText($("eta"), along == null ? "—"
    : speed >= MIN_ETA_SPEED_MPS ? `${formatDuration(along / speed)} at ${speed.toFixed(1)} m/s`
      : "stopped");
}
