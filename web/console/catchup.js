// catchup.js: a console opened (or reloaded) while a run goes on, or
// after it ended, gets the run so far: the server's run's recorded
// telemetry fills the trail, the beacon history and the plots, the tail of
// its log.jsonl the log view, through the same MissionView methods the
// WebSocket feeds, before the live messages take over. What the WebSocket
// brought meanwhile is held (hold()) and fed after the history, without
// what the history already had.

import { get } from "../shared/api.js";
import { everyFor, isEvent, readLog, readTelemetry } from "./runrecord.js";

/** Snapshots read at most: plenty for the trail and plots (about 6 MB). */
const CATCH_UP_SNAPSHOTS = 2000;
/** The log's tail read (bytes): the log view keeps 1500 lines anyway. */
const LOG_TAIL_BYTES = 2 * 1024 * 1024;

const logKey = (r) => `${r.t}\u0000${r.level}\u0000${r.component}\u0000${r.msg}`;

export class CatchUp {
  constructor(view) {
    this.view = view;
    this.held = null;
    this.generation = 0;
  }

  /** Drops a catch-up under way (a replay takes the view). */
  cancel() {
    this.generation += 1;
    this.held = null;
  }

  /** Whether live messages are being held. */
  get holding() {
    return this.held != null;
  }

  /** Holds one live message ({kind: telemetry | log | event, data}). */
  hold(kind, data) {
    this.held.push({ kind, data });
  }

  /**
   * Clears the view, feeds the live run's history, then what came live
   * meanwhile. `now` is the mission time of the newest live snapshot.
   * Resolves to the number of recorded snapshots fed (0 without a live run).
   */
  async run(now) {
    const generation = ++this.generation;
    this.held = [];
    this.view.reset();
    let fed = 0;
    let lastT = -Infinity;
    const seen = new Set();
    try {
      const { runs } = await get("runs");
      // The live run, or this server's run that has just ended.
      const run = runs.find((r) => r.live) ?? runs.find((r) => r.current);
      if (run) {
        const [samples, log] = await Promise.all([
          run.has_record ? readTelemetry(run.id, everyFor(run.tick_hz, now, CATCH_UP_SNAPSHOTS)) : [],
          readLog(run.id, { from: Math.max(0, (run.log_bytes ?? 0) - LOG_TAIL_BYTES) }),
        ]);
        if (generation !== this.generation) return 0;
        for (const s of samples) this.view.telemetry(s);
        fed = samples.length;
        if (samples.length) lastT = samples[samples.length - 1].t;
        let event = null;
        for (const r of log) {
          this.view.log(r);
          seen.add(logKey(r));
          if (isEvent(r)) event = r;
        }
        if (event) this.view.event(event);
      }
    } finally {
      const held = generation === this.generation ? this.held : [];
      if (generation === this.generation) this.held = null;
      for (const { kind, data } of held) {
        if (kind === "telemetry" && data.t >= lastT) this.view.telemetry(data);
        else if (kind === "log" && !seen.has(logKey(data))) this.view.log(data);
        else if (kind === "event" && !seen.has(logKey(data))) this.view.event(data);
      }
      if (generation === this.generation) this.view.render();
    }
    return fed;
  }
}
