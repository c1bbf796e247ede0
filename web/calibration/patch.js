// patch.js: the sample-patch rectangle over the live view. Drag it to move
// it, drag its corner handle to resize it; on release it reports the new
// rectangle in frame pixels (the view may be shown scaled). It stays inside
// the frame.

export class PatchBox {
  /** `onCommit(rect)` when a drag ends with a changed rectangle. */
  constructor(box, handle, img, onCommit) {
    this.box = box;
    this.handle = handle;
    this.img = img;
    this.onCommit = onCommit;
    this.frame = { width: 640, height: 480 };
    this.rect = null;
    this.drag = null;
    box.addEventListener("pointerdown", (ev) => this.start(ev, ev.target === handle ? "resize" : "move"));
    box.addEventListener("pointermove", (ev) => this.move(ev));
    box.addEventListener("pointerup", (ev) => this.end(ev));
    box.addEventListener("pointercancel", () => this.cancel());
  }

  setFrameSize(width, height) {
    this.frame = { width, height };
  }

  /** Frame pixels per CSS pixel. */
  scale() {
    const w = this.img.getBoundingClientRect().width || this.frame.width;
    return this.frame.width / w;
  }

  /** Shows `rect` (frame pixels); `rejected` paints it as the page's overlay does. */
  show(rect, rejected) {
    if (this.drag) return;
    this.rect = { ...rect };
    this.paint();
    this.box.dataset.rejected = String(Boolean(rejected));
  }

  paint() {
    const k = 1 / this.scale();
    const r = this.rect;
    Object.assign(this.box.style, {
      left: `${r.x * k}px`, top: `${r.y * k}px`, width: `${r.width * k}px`, height: `${r.height * k}px`,
    });
    this.box.dataset.x = String(r.x);
    this.box.dataset.y = String(r.y);
    this.box.dataset.width = String(r.width);
    this.box.dataset.height = String(r.height);
  }

  start(ev, mode) {
    if (!this.rect) return;
    ev.preventDefault();
    this.box.setPointerCapture(ev.pointerId);
    this.drag = { mode, x: ev.clientX, y: ev.clientY, from: { ...this.rect } };
    this.box.classList.add("dragging");
  }

  move(ev) {
    if (!this.drag) return;
    const s = this.scale();
    const dx = Math.round((ev.clientX - this.drag.x) * s);
    const dy = Math.round((ev.clientY - this.drag.y) * s);
    const f = this.drag.from;
    const { width: W, height: H } = this.frame;
    if (this.drag.mode === "move") {
      this.rect.x = Math.min(Math.max(0, f.x + dx), W - f.width);
      this.rect.y = Math.min(Math.max(0, f.y + dy), H - f.height);
    } else {
      this.rect.width = Math.min(Math.max(4, f.width + dx), W - f.x);
      this.rect.height = Math.min(Math.max(4, f.height + dy), H - f.y);
    }
    this.paint();
  }

  end(ev) {
    if (!this.drag) return;
    this.box.releasePointerCapture(ev.pointerId);
    const f = this.drag.from;
    this.drag = null;
    this.box.classList.remove("dragging");
    const r = this.rect;
    if (r.x !== f.x || r.y !== f.y || r.width !== f.width || r.height !== f.height) this.onCommit({ ...r });
  }

  cancel() {
    if (!this.drag) return;
    this.rect = this.drag.from;
    this.drag = null;
    this.box.classList.remove("dragging");
    this.paint();
  }
}
