// imagery-upload.js: adds imagery files to the data folder's imagery/ from
// the Map Tool (PUT /api/imagery/{file}, one request per file: an image and
// its world file are picked together), then refreshes the imagery picker.
// Uploading is the operator's: a viewer's page hides it (main.js).

import { call } from "../shared/api.js";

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
      try {
        // The body is the file's bytes, not JSON (call's X-Comeback header
        // is what the server then requires of a cookie-carried change).
        await call("PUT", `imagery/${encodeURIComponent(f.name)}?overwrite=true`, { file: f });
      } catch (e) {
        status("error", `${f.name}: ${e.message}`);
        if (e.status !== 0) input.value = "";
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
