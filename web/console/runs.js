// runs.js: the runs list (GET /api/runs): outcome, config and scenario,
// download links for each run's log.jsonl, summary, record and exports, and
// a Replay button that plays the run on this console (replay.js). Refreshed
// on demand, when a run starts or ends, and every 30 s. Run text reaches
// the page as textContent only.

import { apiUrl, get } from "../shared/api.js";
import { FILES } from "./timeline.js";

const $ = (id) => document.getElementById(id);
/** The files a run without a record (run.mcap) still has. */
const WITHOUT_RECORD = ["log.jsonl", "summary.json"];
let onReplay = () => {};

function link(run, file) {
  const a = document.createElement("a");
  a.href = apiUrl(`runs/${encodeURIComponent(run.id)}/${file}`);
  a.download = `${run.id}.${file}`;
  a.textContent = file;
  return a;
}

function row(run) {
  const tr = document.createElement("tr");
  tr.dataset.testid = `run-${run.id}`;
  const s = run.summary;
  const outcome = run.live ? "running" : s ? `${s.outcome} (${s.reason})` : "—";
  const what = [run.config, run.scenario].filter(Boolean).join(" / ");
  for (const c of [run.id, run.modified ?? "", outcome, what]) {
    const td = document.createElement("td");
    td.textContent = c;
    tr.append(td);
  }
  const files = document.createElement("td");
  const kb = run.size_bytes != null ? ` ${(run.size_bytes / 1024).toFixed(0)} KiB` : "";
  for (const f of FILES.filter((f) => run.has_record || WITHOUT_RECORD.includes(f))) files.append(link(run, f), " ");
  files.append(kb);
  const replay = document.createElement("td");
  const b = document.createElement("button");
  b.type = "button";
  b.textContent = "Replay";
  b.dataset.testid = `replay-${run.id}`;
  // The live run is the live view; a run without a record has no telemetry.
  b.disabled = run.live || !run.has_record;
  b.title = run.live ? "still running: the live view shows it" : run.has_record ? "play this run on the console" : "no record (run.mcap) to replay";
  b.addEventListener("click", () => onReplay(run));
  replay.append(b);
  tr.append(files, replay);
  return tr;
}

function message(tbody, text) {
  tbody.replaceChildren();
  const td = tbody.insertRow().insertCell();
  td.colSpan = 6;
  td.textContent = text;
}

export async function refreshRuns() {
  const tbody = $("runs").tBodies[0];
  try {
    const { runs } = await get("runs");
    tbody.replaceChildren(...runs.map(row));
    if (!runs.length) message(tbody, "no runs yet");
  } catch (e) {
    message(tbody, `runs: ${e.message}`);
  }
}

/** replay(run): the Replay button's action. */
export function setupRuns({ replay } = {}) {
  if (replay) onReplay = replay;
  $("runs-refresh").addEventListener("click", refreshRuns);
  setInterval(refreshRuns, 30000);
  refreshRuns();
}
