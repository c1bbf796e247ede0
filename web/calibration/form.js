// form.js: the settings form <-> a calibration ({vision, camera}, the
// schema of docs/api.md). Every input names its place in the calibration in
// data-field ("vision.margin_r.sigmas"); a 422's `field` marks the input(s)
// at fault. The reference is not an input: it comes from the running
// settings, "sample the patch now" or "clear reference".

const CONTROL_OF = { "camera.gain": "gain", "camera.exposure_ms": "exposure", "camera.white_balance_lock": "white_balance_lock" };

function getPath(obj, path) {
  return path.split(".").reduce((o, k) => (o == null ? undefined : o[k]), obj);
}

function setPath(obj, path, value) {
  const keys = path.split(".");
  const last = keys.pop();
  let o = obj;
  for (const k of keys) {
    if (o[k] == null || typeof o[k] !== "object") o[k] = {};
    o = o[k];
  }
  o[last] = value;
}

export class SettingsForm {
  /** `root`: the panel; `onEdit()` after every user edit. */
  constructor(root, onEdit) {
    this.root = root;
    this.base = null;
    this.support = {};
    this.inputs = [...root.querySelectorAll("[data-field]")];
    this.manual = [...root.querySelectorAll("[data-manual]")];
    for (const el of [...this.inputs, ...this.manual]) {
      el.addEventListener("change", () => {
        this.syncManual();
        onEdit();
      });
    }
  }

  input(field) {
    return this.inputs.find((el) => el.dataset.field === field);
  }

  /** Shows `calibration`; `support` says which camera controls exist. */
  set(calibration, support) {
    this.base = structuredClone(calibration);
    this.support = support ?? {};
    for (const el of this.inputs) {
      const v = getPath(calibration, el.dataset.field);
      if (el.tagName === "SELECT") el.value = v === undefined || v === null ? "" : String(v);
      else el.value = v === undefined || v === null ? "" : String(v);
    }
    for (const box of this.manual) box.checked = getPath(calibration, box.dataset.manual) != null;
    this.syncManual();
    this.clearInvalid();
  }

  /** Disables what the camera lacks and what is left to the camera. */
  syncManual() {
    const missing = [];
    for (const [field, control] of Object.entries(CONTROL_OF)) {
      const has = Boolean(this.support[control]);
      const el = this.input(field);
      const box = this.manual.find((b) => b.dataset.manual === field);
      if (!has) missing.push(control.replaceAll("_", " "));
      if (box) box.disabled = !has;
      el.disabled = !has || (box ? !box.checked : false);
    }
    const note = this.root.querySelector("#camera-note");
    if (note) {
      note.textContent = missing.length ? `this camera has no ${missing.join(", ")} control` : "";
      note.dataset.missing = missing.join(",");
    }
  }

  /** The calibration the form shows. */
  read() {
    const cal = structuredClone(this.base);
    for (const el of this.inputs) {
      const f = el.dataset.field;
      if (f.startsWith("camera.")) continue;
      if (el.tagName === "SELECT") {
        setPath(cal, f, el.value);
      } else if (el.value.trim() === "") {
        setPath(cal, f, null);
      } else {
        setPath(cal, f, Number(el.value));
      }
    }
    cal.camera = {};
    for (const field of Object.keys(CONTROL_OF)) {
      const el = this.input(field);
      let v = null;
      if (!el.disabled) {
        if (el.tagName === "SELECT") v = el.value === "" ? null : el.value === "true";
        else v = el.value.trim() === "" ? null : Number(el.value);
      }
      cal.camera[field.slice("camera.".length)] = v;
    }
    return cal;
  }

  /** The patch rectangle in the inputs, or the one shown last. */
  patch() {
    return this.read().vision.patch;
  }

  setPatch(rect) {
    for (const k of ["x", "y", "width", "height"]) this.input(`vision.patch.${k}`).value = String(rect[k]);
  }

  setReference(reference) {
    this.base.vision.reference = reference;
  }

  clearInvalid() {
    for (const el of this.inputs) el.classList.remove("invalid");
  }

  /** Marks the inputs under `field` ("vision.patch" marks all four). */
  markInvalid(field) {
    this.clearInvalid();
    if (!field) return;
    for (const el of this.inputs) {
      const f = el.dataset.field;
      if (f === field || f.startsWith(`${field}.`)) el.classList.add("invalid");
    }
  }
}
