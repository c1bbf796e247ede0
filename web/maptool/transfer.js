// transfer.js: import zones from a GeoJSON or QGroundControl .plan file
// (file input -> POST /api/maps/import, which does the parsing; inclusion
// fences come back as the bounds) and export the saved map as GeoJSON or
// .plan (GET /api/maps/{name}/export, downloaded through a link).

import { apiUrl, call } from "./api.js";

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
      $(`btn-export-${format}`).addEventListener("click", () => this.export(format));
    }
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
      this.onImported(json, file.name);
      const n = json.zones?.features?.length ?? 0;
      const warn = json.warnings?.length ? ` Warnings: ${json.warnings.join("; ")}` : "";
      this.status(json.warnings?.length ? "warn" : "ok",
        `imported ${n} zone(s) from ${file.name}${json.bounds ? " and the bounds" : ""}.${warn}`);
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
