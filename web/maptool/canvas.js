// canvas.js: the Map Tool's Leaflet map — no tile server (the field has no
// internet): plain background, the console's graticule, a metric scale bar
// — and Geoman's toolbar for polygons, lines and circles (draw, edit,
// drag, remove). Snapping is off: vertices go exactly where clicked, which
// is what a field team expects and what makes drawing repeatable in tests.
// Rectangles are not a zone tool here: Geoman's rectangle draws the map
// bounds, started from the panel's "Draw bounds" button.

import { addGraticule } from "../shared/graticule.js";

export const DEFAULT_VIEW = { center: [39.7905, -119.973], zoom: 15 };

export function createMap(el) {
  const map = L.map(el, { zoomControl: true, minZoom: 3, maxZoom: 22, attributionControl: false, doubleClickZoom: false })
    .setView(DEFAULT_VIEW.center, DEFAULT_VIEW.zoom);
  L.control.scale({ metric: true, imperial: false, maxWidth: 160, position: "bottomleft" }).addTo(map);
  addGraticule(map);
  map.pm.setGlobalOptions({
    snappable: false,
    continueDrawing: false,
    // Self-intersecting polygons rasterise oddly: refuse them while drawing.
    allowSelfIntersection: false,
  });
  map.pm.addControls({
    position: "topleft",
    drawMarker: false,
    drawCircleMarker: false,
    drawText: false,
    drawRectangle: false,
    drawPolyline: true,
    drawPolygon: true,
    drawCircle: true,
    editMode: true,
    dragMode: true,
    cutPolygon: false,
    rotateMode: false,
    removalMode: true,
  });
  // Stable hooks for tests and for the help text ("the polygon tool").
  for (const [cls, id] of [["leaflet-pm-icon-polygon", "tool-polygon"], ["leaflet-pm-icon-polyline", "tool-line"],
    ["leaflet-pm-icon-circle", "tool-circle"], ["leaflet-pm-icon-edit", "tool-edit"],
    ["leaflet-pm-icon-drag", "tool-drag"], ["leaflet-pm-icon-delete", "tool-remove"]]) {
    const icon = el.querySelector(`.${cls}`);
    const button = icon?.closest(".button-container") ?? icon;
    button?.setAttribute("data-testid", id);
  }
  return map;
}
