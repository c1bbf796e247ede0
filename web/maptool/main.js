// main.js: wires the A* Map Tool together. Checks the token first (the
// console link's cookie). Then: Geoman draws zones (ZoneSet) and the
// bounds (BoundsBox); every change marks the drawing unsaved, refreshes the
// zone list and schedules a preview of the blocked cells; files.js saves,
// opens and activates; plan.js previews A* paths on the saved map;
// transfer.js imports and exports; active.js shows the mission's map.
// window.maptool exposes the pieces for tests and for the curious.

import { get, setUnauthorizedHandler } from "../shared/api.js";
import { applyRole } from "../shared/role.js";
import { createMap } from "./canvas.js";
import { ZoneSet, kindOfShape } from "./zones.js";
import { BoundsBox } from "./bounds.js";
import { ZoneList } from "./zonelist.js";
import { Preview } from "./preview.js";
import { PathPreview } from "./plan.js";
import { MapFiles } from "./files.js";
import { Transfer } from "./transfer.js";
import { watchActiveMap } from "./active.js";
import { suggestName } from "./names.js";
import { Imagery } from "../shared/imagery.js";
import { setupImageryUpload } from "./imagery-upload.js";

const $ = (id) => document.getElementById(id);
export const DEFAULT_CELL_M = 70;

function needsToken(detail) {
  $("needs-token").hidden = false;
  $("needs-token-detail").textContent = detail ?? "";
  document.body.classList.add("locked");
}

function cellSize() {
  const v = Number($("cell-size").value);
  return Number.isFinite(v) && v >= 1 && v <= 500 ? v : null;
}

async function start() {
  setUnauthorizedHandler((e) => needsToken(e.message));
  try {
    await get("telemetry");
  } catch (e) {
    if (e.status === 401) return;
    // No mission telemetry is not fatal: the tool still edits and saves.
  }
  // A viewer may look at maps, not change them or the mission's.
  await applyRole(["btn-delete", "btn-save", "btn-overwrite", "btn-activate", "imagery-upload"]);

  const state = { savedName: null, dirty: false };
  const map = createMap($("map"));

  function setDirty(dirty) {
    state.dirty = dirty;
    document.body.dataset.dirty = String(dirty);
    $("dirty").hidden = !dirty;
    plan.explain();
  }

  let quiet = false; // while a map file is being loaded: one preview at the end
  const zones = new ZoneSet(map, (reason) => {
    if (quiet) return;
    if (reason === "edit") list.refreshNumbers();
    else if (reason !== "props") list.render();
    changed();
  });
  const bounds = new BoundsBox(map, (b) => {
    $("bounds-text").textContent = b
      ? `S ${b.south.toFixed(5)}  W ${b.west.toFixed(5)}  N ${b.north.toFixed(5)}  E ${b.east.toFixed(5)}`
      : "none: draw them";
    $("btn-bounds").textContent = b ? "Redraw bounds" : "Draw bounds";
    if (!quiet) changed();
  });
  const list = new ZoneList(zones);

  function requestBody() {
    const b = bounds.get();
    if (!b) return "draw the map bounds (the area the grid covers) first";
    const cell = cellSize();
    if (cell === null) return "cell size: a number of metres from 1 to 500";
    const body = { zones: zones.toFeatureCollection(), bounds: b, cell_m: cell };
    const title = $("save-title").value.trim() || $("save-name").value.trim();
    // The map file's own name ("White Lake, NV"); the file name is in the URL.
    if (title) body.title = title;
    return body;
  }

  function showZoneErrors(errors) {
    zones.setErrors(errors);
    list.showErrors();
  }

  const preview = new Preview(map, { request: requestBody, onZoneErrors: showZoneErrors });
  const plan = new PathPreview(map, { savedName: () => state.savedName, isDirty: () => state.dirty, draft: requestBody, zones });

  function changed() {
    setDirty(true);
    preview.schedule();
  }

  map.on("pm:create", ({ shape, layer }) => {
    if (shape === "Rectangle") {
      bounds.adopt(layer);
      return;
    }
    const kind = kindOfShape(shape);
    if (!kind) {
      layer.remove();
      return;
    }
    zones.add(layer, { kind });
  });
  map.on("pm:remove", ({ layer }) => {
    if (layer === bounds.layer) bounds.clear();
    else if (zones.has(layer)) zones.remove(layer);
  });
  $("btn-bounds").addEventListener("click", () => {
    map.pm.enableDraw("Rectangle", { snappable: false });
  });
  $("btn-bounds-view").addEventListener("click", () => {
    const b = map.getBounds().pad(-0.1);
    bounds.set({ south: b.getSouth(), west: b.getWest(), north: b.getNorth(), east: b.getEast() });
  });
  $("btn-fit").addEventListener("click", () => fit());
  $("cell-size").addEventListener("input", () => {
    $("cell-size").classList.toggle("invalid", cellSize() === null);
    changed();
  });
  $("save-title").addEventListener("input", () => {
    if (!$("save-name").dataset.touched) $("save-name").value = suggestName($("save-title").value);
  });
  $("save-name").addEventListener("input", () => { $("save-name").dataset.touched = "1"; });
  $("btn-new").addEventListener("click", () => {
    quiet = true;
    zones.clear();
    bounds.clear();
    quiet = false;
    state.savedName = null;
    $("save-name").value = "";
    $("save-title").value = "";
    delete $("save-name").dataset.touched;
    $("btn-activate").disabled = true;
    list.render();
    changed();
  });

  function fit() {
    const b = bounds.layer?.getBounds() ?? (zones.layers.length ? zones.group.getBounds() : null);
    if (b?.isValid()) map.fitBounds(b, { padding: [20, 20] });
  }

  /** A map file into the drawing: zones, bounds, cell size, names. */
  function load(file, name) {
    quiet = true;
    try {
      zones.clear();
      zones.addFeatures(file.zones);
      bounds.set(file.bounds);
    } finally {
      quiet = false;
    }
    $("cell-size").value = String(file.cell_m);
    $("save-title").value = file.name ?? name;
    $("save-name").value = name;
    $("save-name").dataset.touched = "1";
    state.savedName = name;
    $("btn-activate").disabled = false;
    list.render();
    fit();
    preview.run();
    setDirty(false);
    document.body.dataset.opened = name;
  }

  const files = new MapFiles({
    body: requestBody,
    state,
    onOpened: load,
    onZoneErrors: showZoneErrors,
    onSaved: (name) => {
      state.savedName = name;
      setDirty(false);
      document.body.dataset.saved = name;
    },
  });

  new Transfer({
    savedName: () => state.savedName,
    isDirty: () => state.dirty,
    onImported: (r) => {
      quiet = true;
      try {
        zones.addFeatures(r.zones);
        if (r.bounds) bounds.set(r.bounds);
      } finally {
        quiet = false;
      }
      list.render();
      fit();
      changed();
    },
  });

  list.render();
  plan.explain();
  setDirty(false);
  preview.run();
  watchActiveMap(map);
  const imagery = new Imagery(map, $("imagery-host"));
  setupImageryUpload(imagery);
  imagery.refresh();
  await files.refresh();
  const wanted = new URLSearchParams(location.search).get("map");
  if (wanted) await files.open(wanted);
  document.body.dataset.ready = "true";
  window.maptool = { map, zones, bounds, preview, plan, files, state, imagery };
}

start();
