// bounds.js: the map's bounds (the mission area the grid covers) as one
// rectangle that Geoman edits and drags like a zone, but that is not a
// zone. Drawn with Geoman's rectangle tool while "draw bounds" is on.

const STYLE = { color: "#5a5040", weight: 2, dashArray: "8 6", fill: false };

export class BoundsBox {
  constructor(map, onChange) {
    this.map = map;
    this.onChange = onChange;
    this.layer = null;
  }

  /** {south, west, north, east} (degrees, 7 decimals) or null. */
  get() {
    if (!this.layer) return null;
    const b = this.layer.getBounds();
    const r = (x) => Math.round(x * 1e7) / 1e7;
    return { south: r(b.getSouth()), west: r(b.getWest()), north: r(b.getNorth()), east: r(b.getEast()) };
  }

  /** Sets the bounds from {south, west, north, east}, or clears them with null. */
  set(b) {
    if (!b) {
      this.clear();
      return;
    }
    const ll = [[b.south, b.west], [b.north, b.east]];
    if (this.layer) {
      this.layer.setBounds(L.latLngBounds(ll));
      this.changed();
    } else {
      this.adopt(L.rectangle(ll));
    }
  }

  /** Takes a rectangle (drawn, or made by set) as the bounds; the old one goes. */
  adopt(rect) {
    if (this.layer && this.layer !== rect) this.layer.remove();
    this.layer = rect;
    rect.isBounds = true;
    rect.setStyle(STYLE);
    rect.bindTooltip("map bounds (the grid covers this)", { sticky: true });
    for (const ev of ["pm:edit", "pm:dragend"]) rect.on(ev, () => this.changed());
    if (!this.map.hasLayer(rect)) rect.addTo(this.map);
    rect.bringToBack();
    this.changed();
  }

  /** Geoman removed it, or the page cleared it. */
  clear() {
    if (!this.layer) return;
    this.layer.remove();
    this.layer = null;
    this.changed();
  }

  changed() {
    this.onChange?.(this.get());
  }
}
