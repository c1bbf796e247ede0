// graticule.js: lat/lon lines with labels, redrawn for the visible area.
// There is no tile server in the field, so this and the scale bar are what
// give the plain background its sense of place and size.

const STEPS = [10, 5, 2, 1, 0.5, 0.2, 0.1, 0.05, 0.02, 0.01, 0.005, 0.002,
  0.001, 0.0005, 0.0002, 0.0001, 0.00005];

function pickStep(span) {
  // Aim for about 4 to 10 lines across the view.
  return STEPS.find((s) => span / s >= 4) ?? STEPS[STEPS.length - 1];
}

function label(value, step, pos, neg) {
  const decimals = Math.max(0, Math.ceil(-Math.log10(step)));
  return `${Math.abs(value).toFixed(decimals)}°${value >= 0 ? pos : neg}`;
}

export function addGraticule(map) {
  const group = L.layerGroup().addTo(map);
  const style = { color: "#8a8170", weight: 1, opacity: 0.45, interactive: false };
  function redraw() {
    group.clearLayers();
    const b = map.getBounds();
    const south = Math.max(b.getSouth(), -85);
    const north = Math.min(b.getNorth(), 85);
    const west = b.getWest();
    const east = b.getEast();
    const step = pickStep(Math.min(north - south, east - west));
    for (let k = Math.ceil(south / step); k * step <= north; k += 1) {
      const lat = k * step;
      group.addLayer(L.polyline([[lat, west], [lat, east]], style));
      group.addLayer(L.marker([lat, west], {
        interactive: false,
        keyboard: false,
        icon: L.divIcon({ className: "grat-label grat-lat", html: label(lat, step, "N", "S"), iconSize: null }),
      }));
    }
    for (let k = Math.ceil(west / step); k * step <= east; k += 1) {
      const lon = k * step;
      group.addLayer(L.polyline([[south, lon], [north, lon]], style));
      group.addLayer(L.marker([south, lon], {
        interactive: false,
        keyboard: false,
        icon: L.divIcon({ className: "grat-label grat-lon", html: label(lon, step, "E", "W"), iconSize: null }),
      }));
    }
  }
  map.on("moveend zoomend resize", redraw);
  map.whenReady(redraw);
  return group;
}
