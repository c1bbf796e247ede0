// status.js: what the detector made of the latest frame (GET
// /api/camera/detection), shown as numbers: the live patch against its
// reference, the colour box, the mask's size and the blob list.

const $ = (id) => document.getElementById(id);
const f3 = (v) => (v == null ? "—" : Number(v).toFixed(3));

function hex(color) {
  return `#${Number(color).toString(16).padStart(6, "0")}`;
}

/** Renders one detection (`d`, the API's JSON). */
export function renderDetection(d) {
  $("frame-index").textContent = `${d.frame_index} (t ${d.t.toFixed(1)} s)`;
  const state = $("patch-state");
  if (d.fallback) {
    state.dataset.state = "fallback";
    state.textContent = "patch rejected: reference used";
  } else {
    state.dataset.state = "live";
    state.textContent = "patch live";
  }
  $("patch-rg").textContent = `${f3(d.patch.mean_r)}, ${f3(d.patch.mean_g)} (± ${f3(d.patch.std_r)}, ${f3(d.patch.std_g)})`;
  $("patch-valid").textContent = `${Math.round(d.patch_valid_fraction * 100)} % of ${d.patch.pixels} px`;
  const drift = $("patch-drift");
  drift.textContent = d.drift == null ? "no reference" : `${d.drift.toFixed(2)} (bound ${d.max_drift})`;
  drift.classList.toggle("bad", d.drift != null && d.drift > d.max_drift);
  const t = d.thresholds;
  $("thresholds").textContent = t
    ? `r ${f3(t.r_min)}–${f3(t.r_max)}, g ${f3(t.g_min)}–${f3(t.g_max)}, sum ${t.sum_min}–${t.sum_max}`
    : "none (no usable patch, no reference)";
  const mask = $("mask-pixels");
  mask.textContent = String(d.mask_pixels);
  mask.dataset.count = String(d.mask_pixels);
  $("blob-count").textContent = String(d.blobs.length);
  const body = document.querySelector("#blobs tbody");
  body.replaceChildren(...d.blobs.slice(0, 20).map((b, i) => {
    const tr = document.createElement("tr");
    tr.className = "blob-row";
    const cells = [
      String(i + 1),
      String(b.area),
      `${b.centroid_x.toFixed(0)}, ${b.centroid_y.toFixed(0)}`,
      `${b.left},${b.top}–${b.right},${b.bottom}`,
    ];
    for (const c of cells) {
      const td = document.createElement("td");
      td.textContent = c;
      tr.append(td);
    }
    const sw = document.createElement("td");
    const span = document.createElement("span");
    span.className = "colour";
    span.style.background = hex(b.color);
    sw.append(span, ` ${hex(b.color)}`);
    tr.append(sw);
    return tr;
  }));
}

/** Shows why there is no frame (the camera failed, the mission ended). */
export function renderNoFrame(message) {
  const cam = $("camera-state");
  cam.dataset.state = "failed";
  cam.textContent = "camera: no frames";
  cam.title = message;
}

export function renderCameraOk() {
  const cam = $("camera-state");
  cam.dataset.state = "ok";
  cam.textContent = "camera live";
  cam.title = "";
}
