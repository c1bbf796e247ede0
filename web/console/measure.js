// measure.js: map furniture for finding things on the ground: the cursor's
// lat/lon, and a measure tool giving the distance and compass bearing
// between two clicks, or from the rover to one click. The result is
// mirrored on #measure-result's data-distance-m / data-bearing-deg.

import { formatLatLon, distanceM, bearingDeg, formatDistance } from "./coords.js";

export class MeasureTool {
  /** roverPos() gives [lat, lon] of the rover, or null. */
  constructor(map, roverPos) {
    this.map = map;
    this.roverPos = roverPos;
    this.mode = null;
    this.points = [];
    this.line = L.polyline([], { color: "#6a1b9a", weight: 3, dashArray: "4 6", interactive: false });
    this.marks = L.layerGroup().addTo(map);
    this.addControl();
    map.on("mousemove", (ev) => this.showCursor(ev.latlng));
    // Heard on the container, before any layer: a click on a zone or the
    // path is Leaflet's event for that layer only, never the map's, and a
    // point to measure to is often exactly there. Clicks on the map's
    // controls and the end of a drag are not points.
    map.getContainer().addEventListener("click", (ev) => {
      if (!this.mode || ev.target.closest(".leaflet-control")) return;
      if (map.dragging && map.dragging.moved()) return;
      this.click(map.mouseEventToLatLng(ev));
    }, true);
  }

  addControl() {
    const self = this;
    const Control = L.Control.extend({
      onAdd() {
        const box = L.DomUtil.create("div", "leaflet-bar map-measure");
        box.id = "map-measure";
        L.DomEvent.disableClickPropagation(box);
        const cursor = L.DomUtil.create("div", "cursor-pos", box);
        cursor.id = "cursor-pos";
        cursor.textContent = "cursor —";
        const row = L.DomUtil.create("div", "row", box);
        const two = L.DomUtil.create("button", "", row);
        two.id = "measure-two";
        two.type = "button";
        two.textContent = "measure";
        two.title = "distance and bearing between two clicks";
        two.addEventListener("click", () => self.start("two"));
        const from = L.DomUtil.create("button", "", row);
        from.id = "measure-rover";
        from.type = "button";
        from.textContent = "from rover";
        from.title = "distance and bearing from the rover to a click";
        from.addEventListener("click", () => self.start("rover"));
        const result = L.DomUtil.create("div", "measure-result", box);
        result.id = "measure-result";
        result.setAttribute("role", "status");
        self.cursorEl = cursor;
        self.resultEl = result;
        return box;
      },
    });
    new Control({ position: "bottomleft" }).addTo(this.map);
  }

  showCursor(ll) {
    this.cursorEl.textContent = `cursor ${formatLatLon(ll.lat, ll.lng)}`;
    this.cursorEl.dataset.lat = String(ll.lat);
    this.cursorEl.dataset.lon = String(ll.lng);
  }

  start(mode) {
    this.mode = mode;
    this.points = [];
    this.line.setLatLngs([]).remove();
    this.marks.clearLayers();
    this.map.getContainer().classList.add("measuring");
    if (mode === "rover") {
      const r = this.roverPos();
      if (!r) {
        this.say("no rover position yet");
        this.stop();
        return;
      }
      this.points = [r];
      this.say("click the point to measure to from the rover");
    } else {
      this.say("click the first point");
    }
  }

  stop() {
    this.mode = null;
    this.map.getContainer().classList.remove("measuring");
  }

  say(text) {
    this.resultEl.textContent = text;
  }

  click(ll) {
    if (!this.mode) return;
    this.points.push([ll.lat, ll.lng]);
    this.marks.addLayer(L.circleMarker(ll, { radius: 4, color: "#6a1b9a", weight: 2, interactive: false }));
    if (this.points.length < 2) {
      this.say("click the second point");
      return;
    }
    const [a, b] = this.points;
    const d = distanceM(a, b);
    const brg = bearingDeg(a, b);
    this.line.setLatLngs([a, b]).addTo(this.marks);
    this.resultEl.dataset.distanceM = d.toFixed(2);
    this.resultEl.dataset.bearingDeg = brg.toFixed(1);
    this.say(`${formatDistance(d)} at ${brg.toFixed(0)}°${this.mode === "rover" ? " from the rover" : ""}`);
    this.stop();
  }
}
