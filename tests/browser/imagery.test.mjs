// imagery.test.mjs: offline imagery in the default demo. The simulator
// writes a GeoTIFF of its world; the console and the Map Tool show it
// under the zones at the right place (the image's pixel under the flag's
// screen position is the red the simulator painted the flag with), the
// opacity slider fades it, and a file added from the Map Tool is stored,
// listed and shown.

import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { REPO, startServer } from "./support/server.mjs";
import { openBrowser, screenshot, telemetry, until } from "./support/browser.mjs";

const SIM_PICTURE = "white_lake_demo_sim.tif";

/** In the page: the image overlay's pixel colour under a lat/lon, and the overlay's placement error in px. */
function probe(page, which, latlng) {
  return page.evaluate(async ([w, ll]) => {
    const map = w === "console" ? window.comeback.map.map : window.maptool.map;
    const img = map.getContainer().querySelector("img.imagery-image");
    if (!img || !img.complete || !img.naturalWidth) return null;
    await img.decode();
    const r = img.getBoundingClientRect();
    const box = map.getContainer().getBoundingClientRect();
    const layer = Object.values(map._layers).find((l) => l._image === img);
    const b = layer.getBounds();
    const nw = map.latLngToContainerPoint(b.getNorthWest());
    const se = map.latLngToContainerPoint(b.getSouthEast());
    const placement = Math.max(Math.abs(r.left - box.left - nw.x), Math.abs(r.top - box.top - nw.y),
      Math.abs(r.right - box.left - se.x), Math.abs(r.bottom - box.top - se.y));
    const p = map.latLngToContainerPoint(ll);
    const fx = (p.x + box.left - r.left) / r.width;
    const fy = (p.y + box.top - r.top) / r.height;
    const canvas = document.createElement("canvas");
    canvas.width = img.naturalWidth;
    canvas.height = img.naturalHeight;
    const ctx = canvas.getContext("2d");
    ctx.drawImage(img, 0, 0);
    const cx = Math.floor(fx * img.naturalWidth);
    const cy = Math.floor(fy * img.naturalHeight);
    // The reddest pixel within one pixel of the spot (rounding at the edge of the dot).
    let best = null;
    for (let dy = -1; dy <= 1; dy += 1) {
      for (let dx = -1; dx <= 1; dx += 1) {
        const d = ctx.getImageData(cx + dx, cy + dy, 1, 1).data;
        if (!best || d[0] - d[1] > best[0] - best[1]) best = [...d];
      }
    }
    const pane = getComputedStyle(map.getPane("imagery")).zIndex;
    const zones = getComputedStyle(map.getPane("overlayPane")).zIndex;
    return { rgba: best, placement, pane: Number(pane), zones: Number(zones), opacity: Number(getComputedStyle(img).opacity) };
  }, [which, latlng]);
}

describe("offline imagery", () => {
  let server;
  let browser;
  let page;
  let tmp;

  before(async () => {
    tmp = fs.mkdtempSync(path.join(os.tmpdir(), "comeback-imagery-"));
    const mapsDir = path.join(tmp, "maps");
    fs.mkdirSync(mapsDir);
    fs.copyFileSync(path.join(REPO, "maps/white_lake.json"), path.join(mapsDir, "white_lake.json"));
    browser = await openBrowser();
    page = browser.page;
    server = await startServer({ speed: 20, args: ["--wait-for-start", "--data-dir", tmp, "--maps-dir", mapsDir] });
    await page.goto(server.url);
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
    if (tmp) fs.rmSync(tmp, { recursive: true, force: true });
  });

  test("the console shows the simulator's picture under the zones, the flag where it is", async () => {
    await until(() => page.$eval("#map", (e) => e.dataset.imagery), { timeoutMs: 30000, what: "imagery chosen" });
    assert.equal(await page.$eval("#map", (e) => e.dataset.imagery), SIM_PICTURE);
    const t = await until(async () => { const x = await telemetry(page); return x.flag ? x : null; }, { what: "the flag" });
    await page.evaluate((f) => window.comeback.map.map.setView(f, 18, { animate: false }), t.flag);
    const p = await until(() => probe(page, "console", t.flag), { what: "the image loaded" });
    assert.ok(p.placement < 1.5, `image corners off by ${p.placement} px`);
    assert.ok(p.pane < p.zones, `imagery pane ${p.pane} under the zones ${p.zones}`);
    assert.ok(p.rgba[0] > 180 && p.rgba[1] < 40 && p.rgba[2] < 40, `pixel under the flag: ${p.rgba}`);
    assert.ok(await page.$$eval("#map .leaflet-overlay-pane path", (l) => l.length) > 0, "zones drawn over it");
    await page.evaluate(() => window.comeback.map.fit());
    await screenshot(page, "imagery-console", { fullPage: false });
    await page.$eval("#imagery-opacity", (e) => { e.value = "0.3"; e.dispatchEvent(new Event("input")); });
    const faded = await probe(page, "console", t.flag);
    assert.ok(Math.abs(faded.opacity - 0.3) < 1e-6, `opacity ${faded.opacity}`);
  });

  test("the Map Tool shows it too and stores an uploaded file", async () => {
    await page.goto(`${server.base}/map-tool.html?map=white_lake`);
    await page.waitForSelector("body[data-ready='true']");
    await until(() => page.$eval("#map", (e) => e.dataset.imagery), { what: "imagery in the Map Tool" });
    const t = await telemetry(page);
    await page.evaluate((f) => window.maptool.map.setView(f, 18, { animate: false }), t.flag);
    const p = await until(() => probe(page, "maptool", t.flag), { what: "the image in the Map Tool" });
    assert.ok(p.rgba[0] > 180 && p.rgba[1] < 40, `pixel under the flag: ${p.rgba}`);
    assert.ok(p.pane < p.zones);
    // Upload: the simulator's GeoTIFF again, under another name.
    const src = path.join(server.runsDir, "imagery", SIM_PICTURE);
    const copy = path.join(tmp, "team_upload.tif");
    fs.copyFileSync(src, copy);
    await page.setInputFiles('[data-testid="imagery-file"]', copy);
    await until(async () => (await page.$eval("#imagery-status", (e) => e.dataset.state)) === "ok", { what: "upload stored" });
    assert.ok(fs.existsSync(path.join(tmp, "imagery", "team_upload.tif")), "stored in the data folder's imagery/");
    const names = await page.$$eval("#imagery-select option", (o) => o.map((x) => x.value));
    assert.ok(names.includes("team_upload.tif"), names.join(","));
    await page.selectOption("#imagery-select", "team_upload.tif");
    await until(() => probe(page, "maptool", t.flag), { what: "the uploaded image shown" });
    await screenshot(page, "imagery-maptool", { fullPage: false });
    // A bad name is refused with a message (sent as the console sends
    // changes: with X-Comeback, which the server requires of the cookie).
    const bad = await page.evaluate(async () => (await fetch("api/imagery/..%2Fx.tif",
      { method: "PUT", headers: { "X-Comeback": "console" }, body: "x" })).status);
    assert.ok(bad === 400 || bad === 404, `bad name: ${bad}`);
    assert.deepEqual(browser.errors.filter((e) => !/status of 4\d\d/.test(e)), []);
  });
});
