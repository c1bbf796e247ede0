// replay.js: a recorded run played on the console's own map, panel, plots,
// log and camera view: it reads the run's telemetry and log (runrecord.js) and feeds
// them, in mission-time order, to the same MissionView methods the live
// feed calls (view.js). Forward (playing, or a jump ahead) feeds what lies
// between; back clears the view and feeds the run again from its start up
// to the chosen time, so what is shown is what was recorded by then. The
// clock runs at 1x to 100x mission time; timeline.js is its bar.

import { everyFor, isEvent, readLog, readTelemetry } from "./runrecord.js";
import { Timeline, findMarkers } from "./timeline.js";

const STEP_MS = 100;
const SPEEDS = [1, 2, 5, 10, 20, 50, 100];
/** Log lines fed at most on one jump (the log view keeps 1500). */
const LOG_JUMP_MAX = 1500;

/** Index of the last snapshot at or before t (sorted by t), -1 if none. */
export function indexAt(samples, t) {
  let lo = 0;
  let hi = samples.length - 1;
  if (hi < 0 || samples[0].t > t) return -1;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (samples[mid].t <= t) lo = mid;
    else hi = mid - 1;
  }
  return lo;
}

export class Replay {
  /** view: the MissionView; onBack(): the operator wants the live run again. */
  constructor({ view, onBack }) {
    this.view = view;
    this.timeline = new Timeline({
      onPlay: (on) => this.setPlaying(on),
      onSpeed: (x) => this.setSpeed(x),
      onSeek: (t) => this.seek(t),
      onBack,
    });
    this.run = null;
    this.samples = [];
    this.log = [];
    this.speed = 10;
    this.playing = false;
    this.timer = null;
    this.generation = 0;
    // The log view's level or components changed: show the log as that
    // filter would have shown it up to now.
    view.logView.onFilter = () => {
      if (this.run && this.samples.length) this.rebuild(this.t);
    };
  }

  get active() {
    return this.run != null;
  }

  /** Loads run (an entry of GET /api/runs) and shows its start. */
  async open(run) {
    this.close();
    const generation = ++this.generation;
    this.run = run;
    this.view.reset();
    this.view.camera?.recorded(run.id);
    this.timeline.open(run.id);
    this.timeline.setSpeed(this.speed);
    const s = run.summary ?? {};
    const seconds = s.mission_time_s ?? run.mission_time_s ?? 3600;
    const tickHz = run.tick_hz ?? (s.ticks && seconds > 0 ? s.ticks / seconds : null);
    const every = everyFor(tickHz, seconds);
    try {
      const [samples, log] = await Promise.all([
        run.has_record
          ? readTelemetry(run.id, every, { onProgress: (n) => this.timeline.status(`loading… ${n} snapshots`) })
          : [],
        readLog(run.id),
      ]);
      if (generation !== this.generation) return;
      if (!samples.length) throw new Error("its record holds no telemetry");
      this.samples = samples;
      // Records are written in order, but not strictly in mission time.
      this.log = log.map((r, i) => [r, i]).sort((a, b) => (a[0].t ?? 0) - (b[0].t ?? 0) || a[1] - b[1]).map((x) => x[0]);
      this.end = samples[samples.length - 1].t;
      this.timeline.ready(this.end, findMarkers(this.log));
      this.timeline.status(`${samples.length} snapshots (every ${every} ticks), ${log.length} log records`);
      this.rebuild(0);
    } catch (e) {
      if (generation === this.generation) this.timeline.status(`cannot replay ${run.id}: ${e.message}`);
    }
  }

  close() {
    this.generation += 1;
    this.setPlaying(false);
    this.run = null;
    this.samples = [];
    this.log = [];
    this.timeline.close();
    this.view.camera?.live();
  }

  setSpeed(x) {
    this.speed = SPEEDS.includes(x) ? x : Math.min(100, Math.max(1, Number.isFinite(x) ? x : 10));
    this.timeline.setSpeed(this.speed);
  }

  setPlaying(on) {
    const play = on && this.samples.length > 0;
    const was = this.playing;
    if (play && this.t >= this.end) this.rebuild(0);
    this.playing = play;
    clearInterval(this.timer);
    this.timer = null;
    if (play) {
      let last = performance.now();
      this.timer = setInterval(() => {
        const now = performance.now();
        const t = Math.min(this.end, this.t + ((now - last) / 1000) * this.speed);
        last = now;
        this.forward(t);
        if (t >= this.end) this.setPlaying(false);
      }, STEP_MS);
    }
    this.timeline.setPlaying(play);
    // Paused: the exact frame of where the clock stopped.
    if (was && !play && Number.isFinite(this.t)) this.view.camera?.at(this.t, false);
  }

  /** To mission time t, either way. */
  seek(t) {
    if (!this.samples.length) return;
    const to = Math.max(0, Math.min(this.end, t));
    if (to >= this.t) this.forward(to);
    else this.rebuild(to);
    // A jump is drawn at once, not at the next repaint.
    this.view.render();
  }

  /** Clears the view and feeds the run from its start to t. */
  rebuild(t) {
    this.view.reset();
    this.shown = -1;
    this.logNext = 0;
    this.t = -Infinity;
    this.forward(t);
    this.view.render();
  }

  /** Feeds what was recorded after the current time, up to t. */
  forward(t) {
    const i = indexAt(this.samples, t);
    for (let k = this.shown + 1; k <= i; k += 1) this.view.telemetry(this.samples[k]);
    this.shown = Math.max(this.shown, i);
    const wanted = [];
    let event = null;
    while (this.logNext < this.log.length && (this.log[this.logNext].t ?? 0) <= t) {
      const r = this.log[this.logNext];
      if (this.view.logView.wants(r)) wanted.push(r);
      if (isEvent(r)) event = r;
      this.logNext += 1;
    }
    for (const r of wanted.slice(-LOG_JUMP_MAX)) this.view.log(r);
    if (event) this.view.event(event);
    this.t = t;
    this.timeline.setTime(t, this.samples[this.shown]);
    // The recorded frame of this time: throttled while playing, exact when
    // paused or scrubbed (camera.js).
    this.view.camera?.at(t, this.playing);
  }
}
