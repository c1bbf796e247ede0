// imagery.js: the team's offline imagery under the zones (GET /api/imagery):
// a single georeferenced image stretched over its lat/lon bounds, or an
// MBTiles tile set by XYZ, in its own pane below the zones and the live
// layers. A picker (none or one of the files) and an opacity slider are
// built into `host`; the choice and the opacity are remembered. Shared by
// the console and the Map Tool. File names reach the page as text only.

import { get, apiUrl } from "./api.js";

const CHOICE_KEY = "comeback.imagery";
const OPACITY_KEY = "comeback.imageryOpacity";

export class Imagery {
  constructor(map, host) {
    this.map = map;
    this.layer = null;
    this.entries = [];
    if (!map.getPane("imagery")) {
      const pane = map.createPane("imagery");
      // Above the (empty) tile pane, below the zones and markers.
      pane.style.zIndex = "250";
      pane.style.pointerEvents = "none";
    }
    const box = document.createElement("div");
    box.className = "imagery-controls";
    box.id = "imagery-controls";
    const label = document.createElement("label");
    label.textContent = "imagery ";
    this.select = document.createElement("select");
    this.select.id = "imagery-select";
    this.select.title = "georeferenced imagery from the maps folder";
    label.append(this.select);
    const op = document.createElement("label");
    op.textContent = "opacity ";
    this.opacity = document.createElement("input");
    this.opacity.type = "range";
    this.opacity.id = "imagery-opacity";
    this.opacity.min = "0";
    this.opacity.max = "1";
    this.opacity.step = "0.05";
    this.opacity.value = localStorage.getItem(OPACITY_KEY) ?? "0.8";
    op.append(this.opacity);
    this.note = document.createElement("div");
    this.note.className = "imagery-note";
    this.note.id = "imagery-note";
    box.append(label, op, this.note);
    host.append(box);
    this.select.addEventListener("change", () => {
      localStorage.setItem(CHOICE_KEY, this.select.value);
      this.show(this.select.value);
    });
    this.opacity.addEventListener("input", () => {
      localStorage.setItem(OPACITY_KEY, this.opacity.value);
      this.layer?.setOpacity(Number(this.opacity.value));
      this.map.getContainer().dataset.imageryOpacity = this.opacity.value;
    });
  }

  /** Reads the list again; keeps the choice if it is still there. */
  async refresh() {
    let list;
    try {
      list = (await get("imagery")).imagery ?? [];
    } catch (e) {
      this.note.textContent = `imagery: ${e.message}`;
      return;
    }
    this.entries = list;
    const usable = list.filter((e) => !e.error);
    const options = [["", "none"], ...usable.map((e) => [e.name, e.name])];
    this.select.replaceChildren(...options.map(([value, text]) => {
      const o = document.createElement("option");
      o.value = value;
      o.textContent = text;
      return o;
    }));
    const broken = list.filter((e) => e.error);
    this.note.textContent = broken.length ? `${broken.length} file(s) cannot be shown: ${broken.map((e) => e.error).join("; ")}` : "";
    // The simulator writes its picture just after the server starts, and a
    // team may drop a file in later: look again while there is none.
    clearTimeout(this.retry);
    if (!usable.length) this.retry = setTimeout(() => this.refresh(), 5000);
    const saved = localStorage.getItem(CHOICE_KEY);
    const pick = usable.some((e) => e.name === saved) ? saved : saved === "" ? "" : usable[0]?.name ?? "";
    this.select.value = pick;
    this.show(pick);
  }

  show(name) {
    this.layer?.remove();
    this.layer = null;
    const el = this.map.getContainer();
    el.dataset.imagery = name;
    const e = this.entries.find((x) => x.name === name);
    if (!e) return;
    const opacity = Number(this.opacity.value);
    const base = `imagery/${encodeURIComponent(e.name)}`;
    if (e.kind === "mbtiles") {
      const t = e.tiles ?? {};
      this.layer = L.tileLayer(apiUrl(`${base}/tiles/{z}/{x}/{y}`), {
        pane: "imagery",
        opacity,
        minZoom: 0,
        maxZoom: 22,
        minNativeZoom: t.minzoom ?? 0,
        maxNativeZoom: t.maxzoom ?? 18,
        bounds: e.bounds ? [[e.bounds.south, e.bounds.west], [e.bounds.north, e.bounds.east]] : undefined,
      });
    } else {
      const b = e.bounds;
      this.layer = L.imageOverlay(apiUrl(`${base}/image.png`), [[b.south, b.west], [b.north, b.east]], {
        pane: "imagery",
        opacity,
        interactive: false,
        className: "imagery-image",
      });
    }
    this.layer.addTo(this.map);
    el.dataset.imageryOpacity = String(opacity);
  }
}
