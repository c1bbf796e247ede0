// preview.js: the live preview of the blocked cells, exactly as the planner
// will see them: the drawing is POSTed to /api/maps/preview (debounced, so
// a vertex drag sends one request, not fifty), and the answer's bitset is
// drawn with the console's mapfile.js (same decoding, same UTM corners).
// Only the newest request's answer is shown.

import { post, ApiError } from "../shared/api.js";
import { mapFileLayers } from "../shared/mapfile.js";

export const DEBOUNCE_MS = 300;
const $ = (id) => document.getElementById(id);

export class Preview {
  /**
   * request() -> the body to send, or a string saying why there is nothing
   * to preview yet; onZoneErrors([{index, name, message}]) after each answer.
   */
  constructor(map, { request, onZoneErrors, onGrid }) {
    this.map = map;
    this.request = request;
    this.onZoneErrors = onZoneErrors;
    this.onGrid = onGrid;
    this.canvas = L.canvas({ padding: 0.5 });
    this.cells = L.layerGroup().addTo(map);
    this.timer = null;
    this.seq = 0;
    this.last = null;
  }

  /** Asks again after DEBOUNCE_MS without a newer change. */
  schedule() {
    clearTimeout(this.timer);
    this.setStatus("pending", "preview: waiting for edits to settle…");
    this.timer = setTimeout(() => this.run(), DEBOUNCE_MS);
  }

  async run() {
    clearTimeout(this.timer);
    const body = this.request();
    const seq = ++this.seq;
    if (typeof body === "string") {
      this.cells.clearLayers();
      this.last = null;
      this.showCount(null);
      this.setStatus("idle", body);
      this.onZoneErrors([]);
      return;
    }
    this.setStatus("busy", "preview: asking the planner…");
    let g;
    try {
      g = await post("maps/preview", body);
    } catch (e) {
      if (seq !== this.seq) return;
      this.onZoneErrors(e.zones ?? []);
      const where = e.field ? ` (${e.field})` : "";
      this.setStatus("error", e instanceof ApiError && e.status
        ? `preview refused: ${e.message}${where}`
        : `preview failed: ${e.message}`);
      $("preview-warnings").replaceChildren();
      return;
    }
    if (seq !== this.seq) return;
    this.last = g;
    this.onZoneErrors([]);
    this.draw(g, body.bounds);
    this.showCount(g);
    this.onGrid?.(g);
    $("preview-warnings").replaceChildren(...(g.warnings ?? []).map((w) => {
      const li = document.createElement("li");
      li.textContent = w;
      return li;
    }));
    this.setStatus("ok", `preview: ${g.width} × ${g.height} cells of ${g.cell_m} m, UTM ${g.utm_zone}${g.utm_letter}`);
  }

  draw(g, bounds) {
    // mapfile.js wants a map file; the preview is one without zones.
    const layers = mapFileLayers({ ...g, bounds, zones: { type: "FeatureCollection", features: [] } }, this.canvas);
    this.cells.clearLayers().addLayer(layers.cells);
  }

  showCount(g) {
    const el = $("preview-cells");
    el.dataset.blockedCells = g ? String(g.blocked_cells) : "";
    el.dataset.totalCells = g ? String(g.total_cells) : "";
    el.textContent = g
      ? `${g.blocked_cells} of ${g.total_cells} cells blocked (${((100 * g.blocked_cells) / Math.max(1, g.total_cells)).toFixed(1)} %)`
      : "—";
  }

  setStatus(state, text) {
    const el = $("preview-status");
    el.dataset.state = state;
    el.textContent = text;
    // Tests wait on this: the preview matches the drawing once it is "ok".
    document.body.dataset.preview = state;
  }
}
