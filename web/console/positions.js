// positions.js: the rover's, the CanSat estimate's and the flag's position
// on the panel: lat/lon in the chosen format (decimal degrees or degrees
// and minutes, remembered), UTM, a copy button (what is copied is shown
// too, for a phone without a clipboard) and "centre the map on it".

import { formatLatLon, formatUtm } from "./coords.js";

const $ = (id) => document.getElementById(id);
const FORMAT_KEY = "comeback.coordFormat";

function setText(el, text) {
  if (el.textContent !== text) el.textContent = text;
}

export class Positions {
  constructor(map) {
    this.map = map;
    this.points = { rover: null, cansat: null, flag: null };
    this.format = localStorage.getItem(FORMAT_KEY) === "dm" ? "dm" : "dd";
    const toggle = $("coord-format");
    toggle.addEventListener("click", () => {
      this.format = this.format === "dd" ? "dm" : "dd";
      localStorage.setItem(FORMAT_KEY, this.format);
      this.render();
    });
    for (const b of document.querySelectorAll("#positions button.copy")) {
      b.addEventListener("click", () => this.copy(b.dataset.copy));
    }
    for (const b of document.querySelectorAll("#positions button.centre")) {
      b.addEventListener("click", () => {
        const p = this.points[b.dataset.centre];
        if (p) this.map.centreOn(p);
        else this.say(`no ${b.dataset.centre} position yet`);
      });
    }
    this.render();
  }

  update(t) {
    this.points.rover = t.rover && Number.isFinite(t.rover.lat) ? [t.rover.lat, t.rover.lon] : null;
    this.points.cansat = t.beacon?.lat != null ? [t.beacon.lat, t.beacon.lon] : null;
    this.points.flag = t.flag ?? this.map.flagPos ?? null;
    this.render();
  }

  render() {
    const toggle = $("coord-format");
    toggle.dataset.format = this.format;
    setText(toggle, this.format === "dd" ? "DD" : "DM");
    for (const [key, p] of Object.entries(this.points)) {
      const ll = $(`pos-${key}`);
      setText(ll, p ? formatLatLon(p[0], p[1], this.format) : "—");
      ll.dataset.lat = p ? String(p[0]) : "";
      ll.dataset.lon = p ? String(p[1]) : "";
      setText($(`utm-${key}`), p ? formatUtm(p[0], p[1]) : "");
    }
  }

  text(key) {
    const p = this.points[key];
    return p ? `${formatLatLon(p[0], p[1], this.format)} (UTM ${formatUtm(p[0], p[1])})` : null;
  }

  async copy(key) {
    const text = this.text(key);
    if (!text) {
      this.say(`no ${key} position yet`);
      return;
    }
    $("copy-status").dataset.copied = text;
    try {
      await navigator.clipboard.writeText(text);
      this.say(`copied ${key}: ${text}`);
    } catch {
      // No clipboard (plain http on another host, or refused): show it to copy by hand.
      this.say(`${key}: ${text} (select to copy)`);
    }
  }

  say(text) {
    setText($("copy-status"), text);
  }
}
