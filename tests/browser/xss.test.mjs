// xss.test.mjs: a zone named like an HTML payload, saved through the API
// and imported as a GeoJSON file, shows its name literally in the
// console's and the Map Tool's tooltips and runs nothing; every page comes
// with the Content-Security-Policy. One server, one page, steps in order;
// the server is killed by pid at the end, also on failure.

import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { REPO, startServer } from "./support/server.mjs";
import { openBrowser, until } from "./support/browser.mjs";

const HOSTILE = '<img src=x onerror="window.__pwned=1">';
const FILE = JSON.parse(fs.readFileSync(path.join(REPO, "maps/white_lake.json"), "utf8"));

/** White Lake's bounds with one square zone named `name`. */
function hostileMap(name) {
  const b = FILE.bounds;
  const lat = (b.south + b.north) / 2;
  const lon = (b.west + b.east) / 2;
  const d = 0.002;
  const ring = [[lon - d, lat - d], [lon + d, lat - d], [lon + d, lat + d], [lon - d, lat + d], [lon - d, lat - d]];
  return {
    title: "hostile",
    bounds: b,
    cell_m: 70,
    zones: {
      type: "FeatureCollection",
      features: [{ type: "Feature", properties: { name, kind: "polygon", margin_m: 0 }, geometry: { type: "Polygon", coordinates: [ring] } }],
    },
  };
}

/** Opens every tooltip on the page's Leaflet map; their text and whether any holds an element other than text. */
function tooltips(page, which) {
  return page.evaluate((w) => {
    // No eval: the page's CSP forbids it.
    const map = w === "console" ? window.comeback.map.map : window.maptool.map;
    const out = [];
    map.eachLayer((l) => {
      if (!l.getTooltip?.()) return;
      l.openTooltip?.(l.getBounds ? l.getBounds().getCenter() : undefined);
      const el = l.getTooltip().getElement();
      if (el) out.push({ text: el.textContent, images: el.querySelectorAll("img").length });
    });
    return out;
  }, which);
}

describe("no script injection", () => {
  let server;
  let browser;
  let page;
  let mapsDir;

  before(async () => {
    mapsDir = fs.mkdtempSync(path.join(os.tmpdir(), "comeback-xss-maps-"));
    fs.copyFileSync(path.join(REPO, "maps/white_lake.json"), path.join(mapsDir, "white_lake.json"));
    browser = await openBrowser();
    page = browser.page;
    server = await startServer({ speed: 5, args: ["--maps-dir", mapsDir, "--wait-for-start"] });
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
    if (mapsDir) fs.rmSync(mapsDir, { recursive: true, force: true });
  });

  test("every page carries the CSP and the security headers", async () => {
    for (const p of ["", "map-tool.html", "calibration.html", "console/main.js", "api/health"]) {
      const r = await fetch(new URL(p, server.base));
      const csp = r.headers.get("content-security-policy") ?? "";
      assert.match(csp, /default-src 'self'/, p);
      assert.match(csp, /frame-ancestors 'none'/, p);
      assert.doesNotMatch(csp, /script-src[^;]*unsafe-inline/, p);
      assert.equal(r.headers.get("x-content-type-options"), "nosniff", p);
      assert.equal(r.headers.get("referrer-policy"), "no-referrer", p);
    }
  });

  test("a hostile zone name saved through the API shows literally in the console", async () => {
    const resp = await page.goto(server.url);
    assert.ok(resp, "a response");
    await until(() => page.evaluate(() => !!window.comeback), { what: "console ready" });
    const put = await page.evaluate(async (body) => {
      const r = await fetch("api/maps/hostile", { method: "PUT", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
      return r.status;
    }, hostileMap(HOSTILE));
    assert.equal(put, 201);
    const act = await page.evaluate(async () => (await fetch("api/maps/hostile/activate", { method: "POST", headers: { "Content-Type": "application/json" }, body: "{}" })).status);
    assert.equal(act, 202);
    const shown = await until(async () => {
      const t = await tooltips(page, "console");
      return t.some((x) => x.text.includes(HOSTILE)) ? t : null;
    }, { timeoutMs: 20000, what: "the console's zone tooltip with the name as text" });
    assert.ok(shown.every((x) => x.images === 0), "no element was made from the name");
    await new Promise((r) => setTimeout(r, 500));
    assert.equal(await page.evaluate(() => window.__pwned), undefined, "nothing ran");
  });

  test("the same name opened and imported in the Map Tool shows literally too", async () => {
    await page.goto(new URL("map-tool.html", server.base).href);
    await until(() => page.evaluate(() => document.body.dataset.ready === "true"), { what: "Map Tool ready" });
    await page.selectOption("#open-select", "hostile");
    await page.click('[data-testid="open"]');
    await until(() => page.evaluate(() => document.body.dataset.opened === "hostile"), { what: "hostile opened" });
    let t = await until(async () => {
      const x = await tooltips(page, "maptool");
      return x.some((y) => y.text.startsWith(HOSTILE)) ? x : null;
    }, { what: "the opened zone's tooltip" });
    assert.ok(t.every((x) => x.images === 0));
    // Imported from a GeoJSON file through the file input.
    const file = path.join(mapsDir, "hostile-import.geojson");
    fs.writeFileSync(file, JSON.stringify(hostileMap(`${HOSTILE} 2`).zones));
    await page.setInputFiles('[data-testid="import-file"]', file);
    t = await until(async () => {
      const x = await tooltips(page, "maptool");
      return x.some((y) => y.text.startsWith(`${HOSTILE} 2`)) ? x : null;
    }, { timeoutMs: 15000, what: "the imported zone's tooltip" });
    assert.ok(t.every((x) => x.images === 0));
    await new Promise((r) => setTimeout(r, 500));
    assert.equal(await page.evaluate(() => window.__pwned), undefined, "nothing ran");
  });
});
