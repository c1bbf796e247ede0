// files.js: the map files on the ground station — the list to open from
// (GET /api/maps), open (GET /api/maps/{name}), save as maps/NAME.json
// (PUT, and on 409 an inline "overwrite?" question before PUT
// ?overwrite=true), delete (DELETE, click twice), and "make this the
// active map" (POST .../activate) for the running mission.

import { call, get, post } from "../shared/api.js";
import { validName } from "./names.js";

const $ = (id) => document.getElementById(id);

export class MapFiles {
  /**
   * body() -> the PUT body (or a string saying what is missing);
   * onOpened(file, name); onSaved(name, reply); onZoneErrors(list); state: {savedName, dirty}.
   */
  constructor({ body, onOpened, onSaved, onZoneErrors, state }) {
    this.body = body;
    this.onOpened = onOpened;
    this.onSaved = onSaved;
    this.onZoneErrors = onZoneErrors;
    this.state = state;
    this.deleteArmed = null;
    $("btn-refresh-maps").addEventListener("click", () => this.refresh());
    $("btn-open").addEventListener("click", () => this.open($("open-select").value));
    $("btn-delete").addEventListener("click", () => this.remove($("open-select").value));
    $("btn-save").addEventListener("click", () => this.save(false));
    $("btn-overwrite").addEventListener("click", () => this.save(true));
    $("btn-overwrite-cancel").addEventListener("click", () => this.askOverwrite(null));
    $("btn-activate").addEventListener("click", () => this.activate());
    $("save-name").addEventListener("input", () => this.askOverwrite(null));
  }

  status(id, state, text) {
    const el = $(id);
    el.dataset.state = state;
    el.textContent = text;
  }

  async refresh(select) {
    let maps;
    try {
      ({ maps } = await get("maps"));
    } catch (e) {
      this.status("open-status", "error", `cannot list maps: ${e.message}`);
      return [];
    }
    const sel = $("open-select");
    const keep = select ?? sel.value;
    sel.replaceChildren(...maps.map((m) => {
      const o = document.createElement("option");
      o.value = m.name;
      o.disabled = !m.valid;
      o.textContent = m.valid
        ? `${m.name} (v${m.version}, ${m.width}×${m.height} × ${m.cell_m} m, ${m.blocked_cells} blocked, ${m.zones} zones)`
        : `${m.name} (invalid: ${m.error ?? "?"})`;
      return o;
    }));
    if (maps.some((m) => m.name === keep)) sel.value = keep;
    $("btn-open").disabled = maps.length === 0;
    $("btn-delete").disabled = maps.length === 0;
    this.status("open-status", "ok", maps.length ? `${maps.length} map file(s)` : "no map files yet");
    return maps;
  }

  async open(name) {
    if (!name) return;
    if (this.state.dirty && !$("btn-open").dataset.armed) {
      // One extra click instead of a modal dialog: unsaved edits would go.
      $("btn-open").dataset.armed = "1";
      this.status("open-status", "warn", "unsaved edits will be lost: click Open again to open anyway");
      setTimeout(() => delete $("btn-open").dataset.armed, 5000);
      return;
    }
    delete $("btn-open").dataset.armed;
    this.status("open-status", "busy", `opening ${name}…`);
    try {
      const file = await get(`maps/${encodeURIComponent(name)}`);
      this.onOpened(file, name);
      this.status("open-status", "ok", `opened maps/${name}.json (version ${file.version})`);
    } catch (e) {
      this.status("open-status", "error", `cannot open ${name}: ${e.message}`);
    }
  }

  async remove(name) {
    if (!name) return;
    if (this.deleteArmed !== name) {
      this.deleteArmed = name;
      this.status("open-status", "warn", `click Delete again to delete maps/${name}.json`);
      setTimeout(() => { if (this.deleteArmed === name) this.deleteArmed = null; }, 5000);
      return;
    }
    this.deleteArmed = null;
    try {
      await call("DELETE", `maps/${encodeURIComponent(name)}`);
      if (this.state.savedName === name) {
        this.state.savedName = null;
        this.state.dirty = true;
      }
      this.status("open-status", "ok", `deleted maps/${name}.json`);
      await this.refresh();
    } catch (e) {
      this.status("open-status", "error", `cannot delete ${name}: ${e.message}`);
    }
  }

  askOverwrite(info) {
    $("overwrite-bar").hidden = !info;
    if (info) $("overwrite-text").textContent = info;
  }

  async save(overwrite) {
    const name = $("save-name").value.trim();
    this.askOverwrite(null);
    if (!validName(name)) {
      this.status("save-status", "error", "file name: letters, digits, _ and - only (1–64), e.g. white_lake_2");
      return;
    }
    const body = this.body();
    if (typeof body === "string") {
      this.status("save-status", "error", body);
      return;
    }
    this.status("save-status", "busy", `saving maps/${name}.json…`);
    let r;
    try {
      r = await call("PUT", `maps/${encodeURIComponent(name)}${overwrite ? "?overwrite=true" : ""}`, { body });
    } catch (e) {
      if (e.status === 409) {
        this.status("save-status", "warn", `maps/${name}.json already exists`);
        this.askOverwrite(`maps/${name}.json already exists. Replace it (its version goes up by one)?`);
        return;
      }
      if (e.zones?.length) this.onZoneErrors(e.zones);
      this.status("save-status", "error", `not saved: ${e.message}${e.field ? ` (${e.field})` : ""}`);
      return;
    }
    const j = r.json ?? {};
    this.onSaved(name, j);
    this.status("save-status", "ok", `saved maps/${j.name ?? name}.json, version ${j.version}, ${j.blocked_cells} blocked cells${r.status === 201 ? " (new file)" : ""}`);
    $("btn-activate").disabled = false;
    await this.refresh(name);
  }

  async activate() {
    const name = this.state.savedName;
    if (!name) {
      this.status("activate-status", "error", "save the map first: the rover loads map files");
      return;
    }
    this.status("activate-status", "busy", `activating ${name}…`);
    try {
      const r = await post(`maps/${encodeURIComponent(name)}/activate`);
      const note = this.state.dirty ? " (the saved version: unsaved edits are not in it)" : "";
      this.status("activate-status", "ok", `sent ${r.activated} v${r.version} to the rover${note}; it re-plans within a second`);
    } catch (e) {
      this.status("activate-status", "error", `not activated: ${e.message}`);
    }
  }
}
