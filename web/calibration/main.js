// main.js: wires the calibration page together. Checks the token first
// (the console link's cookie) and that the rover has a camera blobfinder.
// Then: the live view (MJPEG with the server's overlay) and the mask view
// (MJPEG of the mask alone) stream while the page is open, which is what
// makes the control loop capture frames; the detection is polled twice a
// second for the numbers and the blob list; every edit of the form or the
// patch rectangle is sent as the running settings (PUT /api/calibration),
// applied by the rover from its next frame; profiles save and activate.
// window.calibration exposes the pieces for tests and for the curious.

import { call, get, setUnauthorizedHandler } from "../shared/api.js";
import { SettingsForm } from "./form.js";
import { PatchBox } from "./patch.js";
import { renderCameraOk, renderDetection, renderNoFrame } from "./status.js";
import { Profiles } from "./profiles.js";
import { applyRole } from "../shared/role.js";

const $ = (id) => document.getElementById(id);
const POLL_MS = 500;
const EDIT_DELAY_MS = 350;

function overlayCard(id, detail) {
  $(id).hidden = false;
  $(`${id}-detail`).textContent = detail ?? "";
  document.body.classList.add("locked");
}

function applyStatus(text, state) {
  const el = $("apply-status");
  el.textContent = text;
  el.dataset.state = state;
}

async function start() {
  setUnauthorizedHandler((e) => overlayCard("needs-token", e.message));
  let running;
  try {
    running = await get("calibration");
  } catch (e) {
    if (e.status === 401) return;
    overlayCard("no-camera", e.message);
    document.body.dataset.ready = "true";
    return;
  }

  // Calibration is the operator's: a viewer only watches the patch.
  await applyRole(["btn-sample", "btn-clear-reference", "btn-apply", "btn-activate", "btn-save", "btn-overwrite"]);
  const page = { running, detection: null, revision: running.revision };
  const form = new SettingsForm($("panel"), () => edited());
  const patch = new PatchBox($("patch-box"), $("patch-handle"), $("live"), (rect) => {
    form.setPatch(rect);
    edited();
  });

  function show(state) {
    page.running = state;
    page.revision = state.revision;
    form.set(state.calibration, state.camera_controls);
    patch.setFrameSize(state.frame.width, state.frame.height);
    const aspect = `${state.frame.width} / ${state.frame.height}`;
    $("live-box").style.aspectRatio = aspect;
    $("mask").style.aspectRatio = aspect;
    patch.show(state.calibration.vision.patch, page.detection?.fallback);
    $("revision").textContent = String(state.revision);
    const prof = $("active-profile");
    prof.textContent = state.profile ?? "— (edited)";
    prof.dataset.name = state.profile ?? "";
    const ref = state.calibration.vision.reference;
    $("reference-text").textContent = ref
      ? `reference r ${ref.mean_r.toFixed(3)}, g ${ref.mean_g.toFixed(3)}, brightness ${ref.mean_sum.toFixed(0)}`
      : "no reference: the live patch is always used";
    document.body.dataset.revision = String(state.revision);
  }

  let timer = null;
  function edited() {
    applyStatus("changed", "pending");
    if (!$("auto-apply").checked) return;
    clearTimeout(timer);
    timer = setTimeout(apply, EDIT_DELAY_MS);
  }

  async function send(method, path, body, what) {
    applyStatus(`${what}…`, "busy");
    try {
      const r = await call(method, path, { body });
      if (r.status === 202) {
        applyStatus("queued: the rover has not taken it yet", "warn");
        return;
      }
      show(r.json);
      applyStatus(`${what}: running from the next frame (revision ${r.json.revision})`, "ok");
    } catch (e) {
      form.markInvalid(e.field);
      applyStatus(e.field ? `${e.field}: ${e.message}` : e.message, "error");
    }
  }

  function apply() {
    clearTimeout(timer);
    return send("PUT", "calibration", form.read(), "applied");
  }

  $("btn-apply").addEventListener("click", apply);
  $("btn-revert").addEventListener("click", async () => show(await get("calibration")));
  $("btn-sample").addEventListener("click", () => send("POST", "calibration/sample", undefined, "sampled the patch"));
  $("btn-clear-reference").addEventListener("click", () => {
    form.setReference(null);
    apply();
  });

  const profiles = new Profiles((state) => show(state));
  show(running);
  await profiles.refresh(running.profile ?? undefined);

  // The streams: opening them is what makes the rover capture frames.
  $("live").src = new URL("api/camera/stream?overlay=1", document.baseURI).href;
  $("mask").src = new URL("api/camera/stream?view=mask", document.baseURI).href;
  window.addEventListener("resize", () => patch.show(form.patch(), page.detection?.fallback));
  $("live").addEventListener("load", () => patch.show(form.patch(), page.detection?.fallback), { once: true });

  async function poll() {
    try {
      const d = await get("camera/detection");
      page.detection = d;
      renderDetection(d);
      renderCameraOk();
      patch.show(form.patch(), d.fallback);
      document.body.dataset.detectionRevision = String(d.revision);
    } catch (e) {
      if (e.status === 401) return;
      renderNoFrame(e.message);
    }
    setTimeout(poll, POLL_MS);
  }
  poll();

  window.calibration = { form, patch, profiles, page, apply };
  document.body.dataset.ready = "true";
}

start();
