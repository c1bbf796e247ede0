// transfer.js: import zones from a GeoJSON or QGroundControl .plan file
// (file input -> POST /api/maps/import, which does the parsing; inclusion
// fences come back as the bounds) and export the saved map as GeoJSON or
// .plan (GET /api/maps/{name}/export, downloaded through a link). Whatever
// a file or a format cannot keep (a .plan has no names, margins or lines)
// is listed first, and the import or export happens only once the user
// accepts the list (GET .../export?dry_run=true gives an export's losses;
// an import's are its warnings).

import { apiUrl, call, get } from "../shared/api.js";

const $ = (id) => document.getElementById(id);

/** .plan files are QGroundControl's; anything else is read as GeoJSON. */
export function formatOf(fileName) {
  return /\.plan$/i.test(fileName) ? "plan" : "geojson";
}

export class Transfer {
  /** onImported({zones, bounds, warnings}, fileName); savedName() -> string|null. */
  constructor({ onImported, savedName, isDirty }) {
    this.onImported = onImported;
    this.savedName = savedName;
    this.isDirty = isDirty;
    $("import-file").addEventListener("change", () => this.importFile());
    for (const format of ["geojson", "plan"]) {
      $(`btn-export-${format}`).addEventListener("click", () => this.checkExport(format));
    }
    this.pending = null;
    $("btn-transfer-accept").addEventListener("click", () => {
      const go = this.pending;
      this.hideLosses();
      go?.();
    });
    $("btn-transfer-cancel").addEventListener("click", () => {
      this.hideLosses();
      this.status("ok", "cancelled: nothing imported or exported");
    });
  }

  /** Shows what will be lost; `accept` runs only after "Accept". */
  askLosses(title, losses, acceptLabel, accept) {
    $("transfer-losses-title").textContent = title;
    $("transfer-losses-list").replaceChildren(...losses.map((l) => {
      const li = document.createElement("li");
      li.textContent = l;
      return li;
    }));
    $("btn-transfer-accept").textContent = acceptLabel;
    this.pending = accept;
    $("transfer-losses").hidden = false;
  }

  hideLosses() {
    this.pending = null;
    $("transfer-losses").hidden = true;
  }

  async checkExport(format) {
    const name = this.savedName();
    if (!name) {
      this.status("error", "save the map first: export writes the saved map file");
      return;
    }
    let losses;
    try {
      losses = (await get(`maps/${encodeURIComponent(name)}/export?format=${format}&dry_run=true`)).losses ?? [];
    } catch (e) {
      this.status("error", `cannot export: ${e.message}`);
      return;
    }
    if (!losses.length) {
      this.export(format);
      return;
    }
    this.status("warn", `exporting as ${format} loses ${losses.length} thing(s): see the list`);
    this.askLosses(`A ${format === "plan" ? ".plan" : format} file cannot keep all of maps/${name}.json:`, losses,
      "Export anyway", () => this.export(format));
  }

  status(state, text) {
    const el = $("transfer-status");
    el.dataset.state = state;
    el.textContent = text;
  }

  async importFile() {
    const input = $("import-file");
    const file = input.files?.[0];
    if (!file) return;
    const format = $("import-format").value === "auto" ? formatOf(file.name) : $("import-format").value;
    this.status("busy", `importing ${file.name} as ${format}…`);
    try {
      const text = await file.text();
      const { json } = await call("POST", `maps/import?format=${format}`, { text });
      const n = json.zones?.features?.length ?? 0;
      const done = () => {
        this.onImported(json, file.name);
        const warn = json.warnings?.length ? ` Accepted: ${json.warnings.join("; ")}` : "";
        this.status(json.warnings?.length ? "warn" : "ok",
          `imported ${n} zone(s) from ${file.name}${json.bounds ? " and the bounds" : ""}.${warn}`);
      };
      if (json.warnings?.length) {
        this.status("warn", `${file.name}: check what the import cannot keep before accepting`);
        this.askLosses(`Importing ${n} zone(s) from ${file.name}:`, json.warnings, "Import", done);
      } else {
        done();
      }
    } catch (e) {
      this.status("error", `cannot import ${file.name}: ${e.message}${e.field ? ` (${e.field})` : ""}`);
    } finally {
      input.value = "";
    }
  }

  export(format) {
    const name = this.savedName();
    if (!name) {
      this.status("error", "save the map first: export writes the saved map file");
      return;
    }
    const a = document.createElement("a");
    a.href = apiUrl(`maps/${encodeURIComponent(name)}/export?format=${format}`);
    a.download = `${name}.${format === "plan" ? "plan" : "geojson"}`;
    document.body.append(a);
    a.click();
    a.remove();
    this.status("ok", `exporting the saved maps/${name}.json as ${a.download}${this.isDirty() ? " (unsaved edits are not in it)" : ""}`);
  }
}
