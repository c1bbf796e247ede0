// runrecord.js: reads a recorded run back over the API — its telemetry
// (GET /api/runs/{id}/telemetry, page by page, thinned to a few snapshots
// a mission second so a long run stays bounded) and its run log
// (GET /api/runs/{id}/log.jsonl, whole or only its tail). Used by the
// reload catch-up (catchup.js) and by replay (replay.js).

import { call, get } from "../shared/api.js";

/** Snapshots kept per mission second: the plots keep one every 0.5 s. */
export const PER_SECOND = 2;
/**
 * Most snapshots read for one run, however long it ran: a snapshot is
 * about 3 KB of JSON, and a reload may come over the field's Wi-Fi.
 */
export const MAX_SNAPSHOTS = 4000;
/** Pages asked for at most (the server sends at most 5000 a page). */
const MAX_PAGES = 20;

/**
 * The `every` that keeps PER_SECOND snapshots a mission second and at
 * most `max` over `seconds` of a run recorded at `tickHz` (10 if unknown).
 */
export function everyFor(tickHz, seconds, max = MAX_SNAPSHOTS) {
  const hz = Number.isFinite(tickHz) && tickHz > 0 ? tickHz : 10;
  const ticks = Math.max(1, seconds) * hz;
  return Math.max(1, Math.round(hz / PER_SECOND), Math.ceil(ticks / max));
}

/** The run's snapshots from mission second `from` on, every `every`-th. */
export async function readTelemetry(id, every, { from = 0, onProgress } = {}) {
  const out = [];
  let next = from;
  for (let page = 0; page < MAX_PAGES && next != null; page += 1) {
    const w = await get(`runs/${encodeURIComponent(id)}/telemetry?from=${next}&every=${every}`);
    out.push(...w.telemetry);
    onProgress?.(out.length);
    next = w.next_from;
  }
  return out;
}

/**
 * The run's log records, oldest first. With `from` (a byte offset), only
 * what follows it (HTTP Range), the first, cut line dropped. A line that
 * does not parse (the last one, half written) is skipped.
 */
export async function readLog(id, { from = 0 } = {}) {
  const headers = from > 0 ? { Range: `bytes=${from}-` } : {};
  const res = await call("GET", `runs/${encodeURIComponent(id)}/log.jsonl`, { headers, read: "text" });
  const lines = res.text.split("\n");
  const cut = res.status === 206 && !/^bytes 0-/.test(res.headers.get("Content-Range") ?? "");
  if (cut) lines.shift();
  const out = [];
  for (const line of lines) {
    if (!line) continue;
    try {
      out.push(JSON.parse(line));
    } catch {
      // Half written, or cut by a crash.
    }
  }
  return out;
}

/** The run log's records every viewer is shown as events (as the WebSocket sends them). */
export function isEvent(r) {
  return r.event != null || r.level === "warn" || r.level === "error";
}
