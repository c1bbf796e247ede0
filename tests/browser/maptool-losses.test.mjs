// maptool-losses.test.mjs: the Map Tool says what it cannot keep and plans
// before saving. A polygon named "zone 1" with a 10 m margin is drawn; a
// path is previewed on the unsaved drawing and goes around it; saved and
// exported to .plan, the export first lists the margin and the name it
// drops; imported back, the import lists the names and margins it cannot
// give back before the zone is added; the flag and the live rover are on
// the map for reference.

import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { REPO, startServer } from "./support/server.mjs";
import { openBrowser, screenshot, until } from "./support/browser.mjs";

const ROVER = [39.7905, -119.973];
const CANSAT = [39.7975, -119.966];
/** A square across the direct route, about 40 % of the way out. */
const SQUARE = [[39.7925, -119.9718], [39.7925, -119.9695], [39.7940, -119.9695], [39.7940, -119.9718]];

describe("Map Tool: losses listed, path before saving, flag and rover", () => {
  let server;
  let browser;
  let page;
  let mapsDir;

  before(async () => {
    mapsDir = fs.mkdtempSync(path.join(os.tmpdir(), "comeback-maps-"));
    fs.copyFileSync(path.join(REPO, "maps/white_lake.json"), path.join(mapsDir, "white_lake.json"));
    browser = await openBrowser();
    page = browser.page;
    server = await startServer({ speed: 20, args: ["--maps-dir", mapsDir, "--wait-for-start"] });
    await page.goto(server.url);
    await page.goto(`${server.base}/map-tool.html?map=white_lake`);
    await page.waitForSelector("body[data-ready='true']");
  });

  after(async () => {
    if (page) await screenshot(page, "maptool-losses-final", { fullPage: false }).catch(() => {});
    await browser?.close();
    await server?.stop();
    if (mapsDir) fs.rmSync(mapsDir, { recursive: true, force: true });
  });

  test("the flag and the live rover are drawn", async () => {
    await until(() => page.$eval("#map", (e) => e.dataset.roverLat && e.dataset.flagLat), { what: "rover and flag on the map" });
    assert.ok(await page.$(".live-rover"), "rover marker");
    assert.ok(await page.$(".live-flag"), "flag marker");
    const lat = Number(await page.$eval("#map", (e) => e.dataset.roverLat));
    assert.ok(Math.abs(lat - ROVER[0]) < 1e-3, `rover at ${lat}`);
  });

  test("a path is previewed on the unsaved drawing", async () => {
    // The zone, added as the drawing tools would (Geoman layer + ZoneSet).
    await page.evaluate((sq) => {
      const { map, zones } = window.maptool;
      const layer = L.polygon(sq).addTo(map);
      zones.add(layer, { kind: "polygon" });
    }, SQUARE);
    await page.fill('[data-testid="zone-1-name"]', "zone 1");
    await until(async () => (await page.$eval("#preview-status", (e) => e.dataset.state)) === "ok", { what: "preview ok" });
    assert.equal(await page.$eval("#dirty", (e) => e.hidden), false, "unsaved");
    await page.click('[data-testid="pick-start-goal"]');
    const box = await page.$eval("#map", (e) => { const r = e.getBoundingClientRect(); return { x: r.x, y: r.y }; });
    const pts = await page.evaluate((ll) => ll.map((p) => window.maptool.map.latLngToContainerPoint(p)), [ROVER, CANSAT]);
    for (const p of pts) await page.mouse.click(box.x + p.x, box.y + p.y);
    const length = await until(async () => {
      const s = await page.$eval("#plan-status", (e) => e.dataset.state);
      if (s === "error") throw new Error(`plan: ${await page.textContent("#plan-status")}`);
      const l = await page.$eval("#plan-length", (e) => e.dataset.lengthM);
      return s === "ok" && l ? Number(l) : null;
    }, { what: "a path on the drawing" });
    assert.match(await page.textContent("#plan-which"), /drawing as it is now \(unsaved\)/);
    assert.ok(length > 980, `around the zone: ${length} m`);
    await screenshot(page, "maptool-unsaved-path", { fullPage: false });
  });

  test(".plan export lists the margin and name it drops; the import lists what it cannot give back", async () => {
    await page.fill('[data-testid="save-name"]', "losses");
    await page.click('[data-testid="save"]');
    await until(async () => (await page.$eval("#save-status", (e) => e.dataset.state)) === "ok", { what: "saved" });
    await page.click('[data-testid="export-plan"]');
    await page.waitForSelector("#transfer-losses", { state: "visible" });
    const losses = await page.$$eval("#transfer-losses-list li", (l) => l.map((x) => x.textContent));
    assert.ok(losses.some((l) => /"zone 1": its 10 m margin is dropped/.test(l)), losses.join("\n"));
    assert.ok(losses.some((l) => /"zone 1": its name is dropped .*comes back as "fence \d+"/.test(l)), losses.join("\n"));
    await screenshot(page, "maptool-export-losses", { fullPage: false });
    const [download] = await Promise.all([page.waitForEvent("download"), page.click('[data-testid="transfer-accept"]')]);
    const file = path.join(mapsDir, "losses.plan");
    fs.copyFileSync(await download.path(), file);
    const zonesBefore = await page.$$eval("#zone-list .zone-row", (r) => r.length);

    await page.setInputFiles('[data-testid="import-file"]', file);
    await page.waitForSelector("#transfer-losses", { state: "visible" });
    const warned = await page.$$eval("#transfer-losses-list li", (l) => l.map((x) => x.textContent));
    assert.ok(warned.some((w) => /no zone names or margins/.test(w)), warned.join("\n"));
    assert.equal(await page.$$eval("#zone-list .zone-row", (r) => r.length), zonesBefore, "nothing added before accepting");
    await page.click('[data-testid="transfer-accept"]');
    await until(async () => (await page.$$eval("#zone-list .zone-row", (r) => r.length)) > zonesBefore, { what: "imported zones" });
    assert.match(await page.textContent("#transfer-status"), /imported \d+ zone/);
    assert.deepEqual(browser.errors.filter((e) => !/status of 4\d\d/.test(e)), []);
  });
});
