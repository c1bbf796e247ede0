// plots.js: uPlot charts over the run — rover speed, heading error (the
// direction waypoint_attract asks for, relative to the heading) and distance
// to the current goal (the CanSat in behaviours 1 and 2, the flag in 3).
// Samples are kept at most every MIN_DT_S of mission time; charts redraw at
// most REDRAW_MS apart so a 20 Hz feed costs little. #plots carries
// data-points, data-last-t and data-last-speed (the newest point) for tests.

const MIN_DT_S = 0.5;
const MAX_POINTS = 20000;
const REDRAW_MS = 1000;

const CHARTS = [
  { key: "speed", title: "speed (m/s)", color: "#1565c0" },
  { key: "heading", title: "heading error (°, waypoint_attract)", color: "#6a1b9a" },
  { key: "dist", title: "distance to goal (m)", color: "#2e7d32" },
];

export class Plots {
  constructor(box) {
    this.box = box;
    this.data = { t: [], speed: [], heading: [], dist: [] };
    this.charts = [];
    this.dirty = false;
    this.lastDraw = 0;
    this.sync = uPlot.sync("run");
    for (const c of CHARTS) {
      const div = document.createElement("div");
      div.className = "plot";
      div.dataset.testid = `plot-${c.key}`;
      box.append(div);
      const chart = new uPlot({
        title: c.title,
        width: this.width(),
        height: 150,
        cursor: { sync: { key: this.sync.key } },
        legend: { show: true },
        scales: { x: { time: false } },
        axes: [{ label: "mission time (s)" }, {}],
        series: [{ label: "t (s)" }, { label: c.key, stroke: c.color, width: 1.5, spanGaps: false }],
      }, [[], []], div);
      this.charts.push({ chart, key: c.key });
    }
    window.addEventListener("resize", () => {
      for (const { chart } of this.charts) chart.setSize({ width: this.width(), height: 150 });
    });
    setInterval(() => this.redraw(), REDRAW_MS);
  }

  width() {
    return Math.max(300, Math.floor((this.box.clientWidth || 900) / 3) - 12);
  }

  /** Empties every chart: a replay scrubbing back, or back to the live run. */
  reset() {
    for (const k of Object.keys(this.data)) this.data[k].length = 0;
    this.dirty = true;
    this.redraw();
  }

  push(t) {
    const d = this.data;
    const last = d.t[d.t.length - 1];
    if (last !== undefined && t.t < last) {
      for (const k of Object.keys(d)) d[k].length = 0; // a new run
    } else if (last !== undefined && t.t - last < MIN_DT_S) {
      return;
    }
    const wa = (t.behaviors ?? []).find((b) => b.name === "waypoint_attract");
    const goal = t.active_behavior === 3 ? t.distances?.to_flag_m
      : t.active_behavior === 1 || t.active_behavior === 2 ? t.distances?.to_cansat_m : null;
    d.t.push(t.t);
    d.speed.push(t.rover ? t.rover.speed_mps : null);
    d.heading.push(wa && wa.magnitude !== 0 ? wa.direction_deg : null);
    d.dist.push(goal ?? null);
    if (d.t.length > MAX_POINTS) {
      for (const k of Object.keys(d)) d[k] = d[k].filter((_, i) => i % 2 === 0);
    }
    this.dirty = true;
  }

  redraw() {
    if (!this.dirty) return;
    this.dirty = false;
    for (const { chart, key } of this.charts) chart.setData([this.data.t, this.data[key]]);
    const n = this.data.t.length;
    this.box.dataset.points = String(n);
    // The newest point, for tests: what the charts end with.
    this.box.dataset.lastT = n ? String(this.data.t[n - 1]) : "";
    this.box.dataset.lastSpeed = n && this.data.speed[n - 1] != null ? this.data.speed[n - 1].toFixed(3) : "";
  }
}
