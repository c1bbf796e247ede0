// imagery-upload.js: adds imagery files to the data folder's imagery/ from
// the Map Tool (PUT /api/imagery/{file}, one request per file: an image and
// its world file are picked together), then refreshes the imagery picker.
// Uploading is the operator's: a viewer's page hides it (main.js).

import { apiUrl } from "./api.js";

const $ = (id) => document.getElementById(id);

export function setupImageryUpload(imagery) {
  const input = $("imagery-file");
  const status = (state, text) => {
    const el = $("imagery-status");
    el.dataset.state = state;
    el.textContent = text;
  };
  input.addEventListener("change", async () => {
    const files = [...(input.files ?? [])];
    if (!files.length) return;
    const done = [];
    for (const f of files) {
      status("busy", `uploading ${f.name}…`);
      let res;
      try {
        res = await fetch(apiUrl(`imagery/${encodeURIComponent(f.name)}?overwrite=true`), {
          method: "PUT",
          credentials: "same-origin",
          // The body is the file, not JSON: X-Comeback marks the change as
          // the console's own (the server refuses cookie-carried changes
          // without it).
          headers: { "X-Comeback": "console" },
          body: f,
        });
      } catch (e) {
        status("error", `${f.name}: cannot reach the ground station (${e.message})`);
        return;
      }
      const body = await res.json().catch(() => null);
      if (!res.ok) {
        status("error", `${f.name}: ${body?.error?.message ?? `HTTP ${res.status}`}`);
        input.value = "";
        return;
      }
      done.push(f.name);
    }
    input.value = "";
    await imagery.refresh();
    const bad = imagery.entries.filter((e) => done.includes(e.name) && e.error);
    status(bad.length ? "warn" : "ok", bad.length
      ? `stored ${done.join(", ")}; ${bad.map((e) => e.error).join("; ")}`
      : `stored ${done.join(", ")}`);
  });
}
