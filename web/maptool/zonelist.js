// zonelist.js: the side panel's list of zones, one row each with its kind,
// editable name, safety margin, width (lines) or radius (circles), the
// server's complaint about it (422), and buttons to show or delete it.
// Rows are rebuilt when zones come or go; edits on the map only refresh
// the numbers, so typing in a field never loses focus.

const $ = (id) => document.getElementById(id);

function field(label, testid, value, { type = "text", min, step, title } = {}) {
  const lab = document.createElement("label");
  lab.className = "zone-field";
  lab.textContent = label;
  const input = document.createElement("input");
  input.type = type;
  input.value = value;
  input.setAttribute("data-testid", testid);
  if (min !== undefined) input.min = String(min);
  if (step !== undefined) input.step = String(step);
  if (title) input.title = title;
  lab.append(input);
  return { lab, input };
}

export class ZoneList {
  constructor(zones) {
    this.zones = zones;
    this.el = $("zone-list");
  }

  render() {
    const rows = this.zones.layers.map((layer, i) => this.row(layer, i));
    this.el.replaceChildren(...rows);
    $("zone-count").textContent = String(rows.length);
    $("zone-empty").hidden = rows.length > 0;
  }

  row(layer, i) {
    const z = layer.zone;
    const li = document.createElement("li");
    li.className = "zone-row";
    li.dataset.zoneId = layer.zoneId;
    li.dataset.index = String(i);
    li.dataset.kind = z.kind;
    li.setAttribute("data-testid", `zone-${i}`);

    const head = document.createElement("div");
    head.className = "zone-head";
    const kind = document.createElement("span");
    kind.className = `zone-kind kind-${z.kind}`;
    kind.textContent = z.kind;
    const name = field("", `zone-${i}-name`, z.name, { title: "zone name" });
    name.input.className = "zone-name";
    // An empty name goes to the server too: its 422 then shows on this row.
    name.input.addEventListener("input", () => this.zones.setProp(layer, "name", name.input.value.trim()));
    const show = document.createElement("button");
    show.textContent = "show";
    show.title = "zoom to this zone";
    show.setAttribute("data-testid", `zone-${i}-show`);
    show.addEventListener("click", () => {
      const b = layer.getBounds();
      layer._map?.fitBounds(b.pad(0.5), { maxZoom: 17 });
    });
    const del = document.createElement("button");
    del.textContent = "delete";
    del.className = "danger";
    del.setAttribute("data-testid", `zone-${i}-delete`);
    del.addEventListener("click", () => this.zones.remove(layer));
    head.append(kind, name.lab, show, del);

    const nums = document.createElement("div");
    nums.className = "zone-nums";
    const number = (label, key, value, min, testid) => {
      const f = field(`${label} (m)`, testid, value, { type: "number", min, step: "any" });
      f.input.addEventListener("input", () => {
        const v = Number(f.input.value);
        const ok = f.input.value !== "" && Number.isFinite(v) && (key === "margin_m" ? v >= 0 : v > 0);
        f.input.classList.toggle("invalid", !ok);
        if (ok) this.zones.setProp(layer, key, v);
      });
      nums.append(f.lab);
      return f.input;
    };
    number("margin", "margin_m", z.margin_m, 0, `zone-${i}-margin`);
    if (z.kind === "line") number("width", "width_m", z.width_m, 0, `zone-${i}-width`);
    if (z.kind === "circle") {
      const r = number("radius", "radius_m", layer.getRadius().toFixed(1), 0, `zone-${i}-radius`);
      r.classList.add("zone-radius");
    }

    const err = document.createElement("div");
    err.className = "zone-error";
    err.setAttribute("data-testid", `zone-${i}-error`);
    err.setAttribute("role", "alert");
    err.textContent = layer.zoneError ?? "";
    err.hidden = !layer.zoneError;
    li.classList.toggle("has-error", Boolean(layer.zoneError));
    li.append(head, nums, err);
    return li;
  }

  /** After a map edit: refresh the numbers that Geoman can change (circle radius). */
  refreshNumbers() {
    for (const li of this.el.children) {
      const layer = this.zones.byId(li.dataset.zoneId);
      const r = li.querySelector(".zone-radius");
      if (layer && r && document.activeElement !== r) r.value = layer.getRadius().toFixed(1);
    }
  }

  /** Shows the server's per-zone messages next to their rows. */
  showErrors() {
    for (const li of this.el.children) {
      const layer = this.zones.byId(li.dataset.zoneId);
      const err = li.querySelector(".zone-error");
      err.textContent = layer?.zoneError ?? "";
      err.hidden = !layer?.zoneError;
      li.classList.toggle("has-error", Boolean(layer?.zoneError));
    }
  }
}
