// profiles.js: named calibrations under the server's calibration/ folder
// ("noon", "late_afternoon"): list them, save the running settings under a
// name (asking before replacing one), make one the running settings.

import { call, get } from "../shared/api.js";

const $ = (id) => document.getElementById(id);
const NAME = /^[A-Za-z0-9_-]{1,64}$/;

function status(text, state = "ok") {
  const el = $("profile-status");
  el.textContent = text;
  el.dataset.state = state;
}

export class Profiles {
  /** `onActivated(state)` with the running settings after an activation. */
  constructor(onActivated) {
    this.onActivated = onActivated;
    $("btn-refresh-profiles").addEventListener("click", () => this.refresh());
    $("btn-save").addEventListener("click", () => this.save(false));
    $("btn-overwrite").addEventListener("click", () => this.save(true));
    $("btn-overwrite-cancel").addEventListener("click", () => { $("overwrite-bar").hidden = true; });
    $("btn-activate").addEventListener("click", () => this.activate());
  }

  async refresh(select) {
    try {
      const list = await get("calibration/profiles");
      const sel = $("profile-select");
      const keep = select ?? sel.value ?? list.active;
      sel.replaceChildren(...list.profiles.map((p) => {
        const o = document.createElement("option");
        o.value = p.name;
        o.textContent = p.valid ? p.name : `${p.name} (unreadable: ${p.error})`;
        o.disabled = !p.valid;
        return o;
      }));
      if (keep && list.profiles.some((p) => p.name === keep)) sel.value = keep;
      sel.dataset.count = String(list.profiles.length);
      return list;
    } catch (e) {
      status(e.message, "error");
      return null;
    }
  }

  /** Saves the running settings (empty body) under the typed name. */
  async save(overwrite) {
    $("overwrite-bar").hidden = true;
    const name = $("profile-name").value.trim();
    if (!NAME.test(name)) {
      status("a profile name is 1-64 letters, digits, _ or -", "error");
      return;
    }
    try {
      const r = await call("PUT", `calibration/profiles/${name}${overwrite ? "?overwrite=true" : ""}`);
      // The list first, then the word: "saved" means the list shows it.
      await this.refresh(name);
      status(r.status === 201 ? `saved calibration/${name}.toml` : `replaced calibration/${name}.toml`);
    } catch (e) {
      if (e.status === 409) {
        $("overwrite-text").textContent = `calibration/${name}.toml exists.`;
        $("overwrite-bar").hidden = false;
        status("");
      } else {
        status(e.message, "error");
      }
    }
  }

  async activate() {
    const name = $("profile-select").value;
    if (!name) return;
    status(`activating ${name}…`, "busy");
    try {
      const r = await call("POST", `calibration/profiles/${name}/activate`);
      if (r.status === 202) {
        status(`${name} queued: the rover has not taken it yet`, "warn");
        return;
      }
      status(`${name} is running`);
      this.onActivated(r.json);
    } catch (e) {
      status(e.field ? `${name}: ${e.message}` : e.message, "error");
    }
  }
}
