// runs.js: the runs list (GET /api/runs) with a download link for each
// run's log.jsonl. Refreshed on demand, when a run starts or ends, and
// every 30 s.

import { apiUrl, get } from "./api.js";

const $ = (id) => document.getElementById(id);

function row(run) {
  const tr = document.createElement("tr");
  tr.dataset.testid = `run-${run.id}`;
  const s = run.summary;
  const outcome = run.live ? "running" : s ? `${s.outcome} (${s.reason})` : "—";
  const kb = run.log_bytes != null ? `${(run.log_bytes / 1024).toFixed(0)} KiB` : "";
  const cells = [run.id, run.modified ?? "", outcome];
  for (const c of cells) {
    const td = document.createElement("td");
    td.textContent = c;
    tr.append(td);
  }
  const td = document.createElement("td");
  const a = document.createElement("a");
  a.href = apiUrl(`runs/${encodeURIComponent(run.id)}/log.jsonl`);
  a.download = `${run.id}.log.jsonl`;
  a.textContent = `log.jsonl ${kb}`;
  td.append(a);
  tr.append(td);
  return tr;
}

export async function refreshRuns() {
  const tbody = $("runs").tBodies[0];
  try {
    const { runs } = await get("runs");
    tbody.replaceChildren(...runs.map(row));
    if (!runs.length) {
      const td = tbody.insertRow().insertCell();
      td.colSpan = 4;
      td.textContent = "no runs yet";
    }
  } catch (e) {
    tbody.replaceChildren();
    const tr = tbody.insertRow();
    const td = tr.insertCell();
    td.colSpan = 4;
    td.textContent = `runs: ${e.message}`;
  }
}

export function setupRuns() {
  $("runs-refresh").addEventListener("click", refreshRuns);
  setInterval(refreshRuns, 30000);
  refreshRuns();
}
