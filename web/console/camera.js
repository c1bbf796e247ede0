// camera.js: the console's camera view (#sec-camera), one <img> for the
// live mission and for a replay. Live: the rover's camera as an MJPEG
// stream (GET /api/camera/stream), only while the operator has it shown,
// because watching makes the control loop capture frames. Replay: the
// recorded frame at the replay's time (GET /api/runs/{id}/frame.jpg?t=),
// shown by default (it costs the rover nothing). The run's frame extent
// (GET /api/runs/{id}/frames) is read first: no frame is asked for before
// the first one, nor in a run that recorded none. One request at a time and
// the latest time wins: a time asked for while a request is out replaces
// any other waiting, and is fetched when the request is done. While playing
// at most one request every PLAY_MS; paused or scrubbed, the exact time at
// once. The frame's own time (X-Frame-T) is shown under it.

import { apiUrl, call, get } from "../shared/api.js";

const $ = (id) => document.getElementById(id);
/** While a replay plays, frames are asked for at most this often (ms). */
export const PLAY_MS = 300;

export class CameraView {
  constructor() {
    this.img = $("camera-view");
    this.status = $("camera-status");
    this.toggle = $("camera-toggle");
    this.mode = "live";
    this.run = null;
    // Shown or not, per mode: live costs the rover, a replay does not.
    this.shown = { live: false, replay: true };
    this.wanted = null;
    this.lastT = null;
    this.inflight = false;
    this.lastRequest = -Infinity;
    this.timer = null;
    this.objectUrl = null;
    this.toggle.addEventListener("click", () => {
      this.shown[this.mode] = !this.shown[this.mode];
      this.apply();
    });
    this.apply();
  }

  /** The live camera (streamed while shown). */
  live() {
    this.mode = "live";
    this.run = null;
    this.wanted = null;
    this.lastT = null;
    this.apply();
  }

  /** Frames of recorded run `id`, by time (`at`). */
  recorded(id) {
    this.mode = "replay";
    this.run = id;
    this.wanted = null;
    this.lastT = null;
    // Until the extent is known, times asked for wait (the latest).
    this.extent = null;
    this.apply();
    get(`runs/${encodeURIComponent(id)}/frames`).then(
      (e) => {
        if (this.run !== id) return;
        this.extent = e;
        this.pump();
      },
      (e) => {
        if (this.run !== id) return;
        this.extent = { count: 0, error: e.message };
        this.pump();
      },
    );
  }

  /** The replay is at mission time t (playing: throttled). */
  at(t, playing) {
    if (this.mode !== "replay" || !Number.isFinite(t)) return;
    this.wanted = { t, playing };
    this.lastT = t;
    if (this.shown.replay) this.pump();
  }

  apply() {
    const on = this.shown[this.mode];
    this.toggle.textContent = on ? "Hide" : "Show";
    this.toggle.setAttribute("aria-pressed", String(on));
    const box = $("sec-camera");
    box.dataset.mode = this.mode;
    box.dataset.shown = String(on);
    clearTimeout(this.timer);
    this.timer = null;
    this.clear();
    if (!on) {
      this.status.textContent = this.mode === "live" ? "hidden (showing it makes the rover capture frames)" : "hidden";
      return;
    }
    if (this.mode === "live") {
      this.img.onerror = () => this.none("no live camera");
      this.img.onload = null;
      this.img.src = apiUrl("camera/stream");
      this.img.hidden = false;
      this.status.textContent = "live";
    } else {
      this.img.onerror = null;
      this.img.onload = null;
      this.status.textContent = "recorded frames";
      // Shown again: the frame of where the replay is.
      if (!this.wanted && this.lastT != null) this.wanted = { t: this.lastT, playing: false };
      if (this.wanted) this.pump();
    }
  }

  /** Stops the stream or drops the frame shown. */
  clear() {
    this.img.onerror = null;
    this.img.onload = null;
    this.img.removeAttribute("src");
    this.img.hidden = true;
    delete this.img.dataset.t;
    delete this.img.dataset.frameT;
    this.img.dataset.state = "";
    if (this.objectUrl) URL.revokeObjectURL(this.objectUrl);
    this.objectUrl = null;
  }

  none(text) {
    this.img.hidden = true;
    this.img.dataset.state = "none";
    this.status.textContent = text;
  }

  pump() {
    if (this.inflight || !this.wanted || this.timer || !this.extent) return;
    if (!this.shown.replay) return;
    const { count, first_t: first, error } = this.extent;
    if (!count || this.wanted.t < first) {
      // Nothing to ask for: no frames, or none yet at this time.
      const { t } = this.wanted;
      this.wanted = null;
      this.img.dataset.t = String(t);
      delete this.img.dataset.frameT;
      this.none(error ? `frames: ${error}` : !count ? "this run recorded no camera frames"
        : `no recorded frame at ${t.toFixed(1)} s (the first is at ${first.toFixed(1)} s)`);
      return;
    }
    const wait = this.wanted.playing ? this.lastRequest + PLAY_MS - performance.now() : 0;
    if (wait > 0) {
      this.timer = setTimeout(() => {
        this.timer = null;
        this.pump();
      }, wait);
      return;
    }
    const { t } = this.wanted;
    this.wanted = null;
    this.fetchFrame(this.run, t);
  }

  async fetchFrame(run, t) {
    this.inflight = true;
    this.lastRequest = performance.now();
    const path = `runs/${encodeURIComponent(run)}/frame.jpg?t=${t}`;
    try {
      let res;
      try {
        res = await call("GET", path, { read: "blob" });
      } catch (e) {
        if (e.status === 0) throw e;
        if (run !== this.run || this.mode !== "replay" || !this.shown.replay) return;
        this.img.dataset.t = String(t);
        delete this.img.dataset.frameT;
        this.none(e.status === 404 ? `no recorded frame at ${t.toFixed(1)} s` : e.message);
        return;
      }
      const frameT = res.headers.get("X-Frame-T") ?? "";
      const blob = res.blob;
      if (run !== this.run || this.mode !== "replay" || !this.shown.replay) return;
      const objectUrl = URL.createObjectURL(blob);
      await new Promise((resolve) => {
        this.img.onload = resolve;
        this.img.onerror = resolve;
        this.img.src = objectUrl;
      });
      if (this.objectUrl) URL.revokeObjectURL(this.objectUrl);
      this.objectUrl = objectUrl;
      this.img.hidden = false;
      this.img.dataset.t = String(t);
      this.img.dataset.frameT = frameT;
      this.img.dataset.state = "frame";
      this.status.textContent = `recorded frame of ${Number(frameT).toFixed(1)} s`;
    } catch (e) {
      this.none(`frame: ${e.message}`);
    } finally {
      this.inflight = false;
      this.pump();
    }
  }
}
