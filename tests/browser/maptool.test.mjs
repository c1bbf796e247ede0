// maptool.test.mjs: the A* Map Tool against a running simulation. Opens
// White Lake, starts the mission and pauses it once it has planned its
// route, draws a polygon with Geoman (clicking points on the map, snapping
// off) across that route, watches the preview's blocked-cell count rise,
// saves it under a new name (and answers the 409 with "overwrite"),
// previews an A* path on it, makes it the active map and checks that the
// mission re-plans: telemetry names the new map, its planner path stays out
// of the new cells (decoded from GET /api/maps/{name}) and differs from the
// route it replaced, which crossed them. Page errors are allowed only where
// a refusal is the point (the 409, the 422). Steps share one server and one
// page, in order; the server is killed by pid at the end, also on failure.

import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { REPO, startServer } from "./support/server.mjs";
import { openBrowser, screenshot, telemetry, until } from "./support/browser.mjs";
import { gridOf, newlyBlocked, pathHits } from "./support/grid.mjs";

const SPEED = Number(process.env.COMEBACK_TEST_SPEED ?? 20);
const NEW_MAP = "white_lake_detour";
// White Lake (maps/README.md): rover start/flag and the CanSat landing area.
const ROVER = [39.7905, -119.973];
const CANSAT = [39.7975, -119.966];

/** Real milliseconds to allow for `s` seconds of mission time, with room to spare. */
const mission = (s) => Math.ceil((s / SPEED) * 1000 * 1.5) + 10000;

/**
 * A band across `route` ([[lat, lon], ...], the mission's planned path),
 * 62 % of its length out (beyond White Lake's own line at 50 % of the
 * direct route): 800 m long, 80 m thick, square to the leg it cuts, so the
 * route planned before it always crosses it.
 */
function band(route) {
  const kx = 111320 * Math.cos((ROVER[0] * Math.PI) / 180);
  const ky = 110950;
  const xy = route.map(([lat, lon]) => [lon * kx, lat * ky]);
  const legs = xy.slice(1).map((b, k) => Math.hypot(b[0] - xy[k][0], b[1] - xy[k][1]));
  let along = 0.62 * legs.reduce((a, b) => a + b, 0);
  let k = 0;
  while (k < legs.length - 1 && along > legs[k]) {
    along -= legs[k];
    k += 1;
  }
  const [a, b] = [xy[k], xy[k + 1]];
  const u = [(b[0] - a[0]) / legs[k], (b[1] - a[1]) / legs[k]]; // along the leg (east, north)
  const v = [u[1], -u[0]]; // across it
  const c = [a[0] + along * u[0], a[1] + along * u[1]];
  const at = (p, q) => [(c[1] + p * u[1] + q * v[1]) / ky, (c[0] + p * u[0] + q * v[0]) / kx];
  return [at(-40, -400), at(40, -400), at(40, 400), at(-40, 400)];
}

/** Page fetch of an API path (the page has the cookie). */
function api(page, method, p, body) {
  return page.evaluate(async ([m, url, b]) => {
    // Every change is JSON, as the console sends it (the server refuses
    // cookie-carried changes that are not: cross-site forms).
    const change = m !== "GET";
    const r = await fetch(`api/${url}`, { method: m, headers: change ? { "Content-Type": "application/json" } : {}, body: b ? JSON.stringify(b) : change ? "{}" : undefined });
    const text = await r.text();
    return { status: r.status, json: text ? JSON.parse(text) : null };
  }, [method, p, body]);
}

describe("A* Map Tool", () => {
  let server;
  let browser;
  let page;
  let mapsDir;
  let before_cells;
  let oldPath;

  before(async () => {
    mapsDir = fs.mkdtempSync(path.join(os.tmpdir(), "comeback-maps-"));
    fs.copyFileSync(path.join(REPO, "maps/white_lake.json"), path.join(mapsDir, "white_lake.json"));
    browser = await openBrowser();
    page = browser.page;
    // Held until the test starts it, so the rover is still near its start
    // when the new map arrives.
    server = await startServer({ speed: SPEED, args: ["--maps-dir", mapsDir, "--wait-for-start"] });
  });

  after(async () => {
    if (page) await screenshot(page, "maptool-final", { fullPage: false }).catch(() => {});
    await browser?.close();
    await server?.stop();
    if (mapsDir) fs.rmSync(mapsDir, { recursive: true, force: true });
  });

  test("the console link's cookie opens the Map Tool, which lists the maps", async () => {
    await page.goto(server.url);
    await page.goto(new URL("map-tool.html", server.base).href);
    await until(() => page.evaluate(() => document.body.dataset.ready === "true"), { what: "Map Tool ready" });
    assert.equal(await page.$eval("#needs-token", (e) => e.hidden), true);
    const options = await page.$$eval("#open-select option", (o) => o.map((x) => x.value));
    assert.deepEqual(options, ["white_lake"]);
    assert.ok(await page.$("#map .leaflet-control-scale"), "scale bar");
    assert.ok(await page.$$eval("#map .grat-label", (l) => l.length) > 2, "graticule labels");
    for (const id of ["tool-polygon", "tool-line", "tool-circle", "tool-edit", "tool-drag", "tool-remove"]) {
      assert.ok(await page.$(`[data-testid="${id}"]`), `Geoman button ${id}`);
    }
    assert.equal(await page.evaluate(() => window.maptool.map.pm.getGlobalOptions().snappable), false, "snapping off");
  });

  test("opening white_lake loads its zone, bounds, cell size and preview", async () => {
    await page.selectOption("#open-select", "white_lake");
    await page.click('[data-testid="open"]');
    await until(() => page.evaluate(() => document.body.dataset.opened === "white_lake"), { what: "white_lake opened" });
    assert.equal(await page.inputValue("#cell-size"), "70");
    assert.equal(await page.$$eval("#zone-list .zone-row", (r) => r.length), 1);
    assert.equal(await page.inputValue('[data-testid="zone-0-name"]'), "no-go line");
    assert.equal(await page.inputValue('[data-testid="zone-0-width"]'), "10");
    assert.equal(await page.inputValue('[data-testid="zone-0-margin"]'), "15");
    const file = JSON.parse(fs.readFileSync(path.join(mapsDir, "white_lake.json"), "utf8"));
    const expected = gridOf(file).blocked.reduce((a, b) => a + b, 0);
    before_cells = await until(async () => {
      const s = await page.$eval("#preview-status", (e) => e.dataset.state);
      if (s === "error") throw new Error(`preview: ${await page.textContent("#preview-status")}`);
      const n = await page.$eval("#preview-cells", (e) => e.dataset.blockedCells);
      return s === "ok" && n ? Number(n) : null;
    }, { timeoutMs: 15000, what: "a preview of white_lake" });
    // The preview is the planner's own rasterisation of the same zones.
    assert.equal(before_cells, expected, "preview cells = the file's cells");
    assert.equal(await page.$eval("#dirty", (e) => e.hidden), true, "just opened: nothing unsaved");
    await screenshot(page, "maptool-opened", { fullPage: false });
  });

  test("a polygon drawn with Geoman across the mission's route raises the blocked-cell count", async () => {
    // The mission's own route first: started, planned once the beacon is
    // GOOD, then paused so the rover waits for the new map before the band.
    const started = await api(page, "POST", "mission/start");
    assert.ok(started.status < 300, `mission/start: ${JSON.stringify(started)}`);
    await until(async () => {
      const t = await telemetry(page);
      return t.mission_state === "running" && t.planner?.path?.length >= 2;
    }, { timeoutMs: mission(700), everyMs: 100, what: "a running mission with a planned path (beacon GOOD)" });
    const paused = await api(page, "POST", "mission/pause");
    assert.ok(paused.status < 300, `mission/pause: ${JSON.stringify(paused)}`);
    const held = await until(async () => {
      const t = await telemetry(page);
      return t.mission_state === "paused" ? t : null;
    }, { what: "the mission paused" });
    oldPath = held.planner.path;
    await page.click('[data-testid="tool-polygon"]');
    assert.equal(await page.evaluate(() => window.maptool.map.pm.globalDrawModeEnabled()), true, "draw mode on");
    const box = await page.$eval("#map", (e) => { const r = e.getBoundingClientRect(); return { x: r.x, y: r.y }; });
    const pts = await page.evaluate((ll) => ll.map((p) => window.maptool.map.latLngToContainerPoint(p)), band(oldPath));
    for (const p of [...pts, pts[0]]) {
      await page.mouse.click(box.x + p.x, box.y + p.y);
      await new Promise((r) => setTimeout(r, 150));
    }
    await until(async () => (await page.$$eval("#zone-list .zone-row", (r) => r.length)) === 2, { what: "a second zone row" });
    assert.equal(await page.evaluate(() => window.maptool.map.pm.globalDrawModeEnabled()), false, "draw mode ended");
    assert.equal(await page.$eval('[data-testid="zone-1"]', (e) => e.dataset.kind), "polygon");
    await page.fill('[data-testid="zone-1-name"]', "detour band");
    await page.fill('[data-testid="zone-1-margin"]', "10");
    const after_cells = await until(async () => {
      const s = await page.$eval("#preview-status", (e) => e.dataset.state);
      if (s === "error") throw new Error(`preview: ${await page.textContent("#preview-status")}`);
      const n = Number(await page.$eval("#preview-cells", (e) => e.dataset.blockedCells || 0));
      return s === "ok" && n > before_cells ? n : null;
    }, { timeoutMs: 15000, what: "the preview's count to rise" });
    // 800 m x 80 m + 10 m margin on 70 m cells: well over a dozen cells.
    assert.ok(after_cells - before_cells >= 20, `cells ${before_cells} -> ${after_cells}`);
    assert.equal(await page.$eval("#dirty", (e) => e.hidden), false, "unsaved badge");
    const fc = await page.evaluate(() => window.maptool.zones.toFeatureCollection());
    assert.deepEqual(fc.features[1].properties, { name: "detour band", kind: "polygon", margin_m: 10 });
    assert.equal(fc.features[1].geometry.coordinates[0].length, 5, "4 corners, closed ring");
    await screenshot(page, "maptool-drawn", { fullPage: false });
  });

  test("save under a new name; a second save asks before overwriting", async () => {
    await page.fill('[data-testid="save-title"]', NEW_MAP);
    await page.fill('[data-testid="save-name"]', NEW_MAP);
    await page.click('[data-testid="save"]');
    await until(async () => {
      const s = await page.$eval("#save-status", (e) => e.dataset.state);
      if (s === "error") throw new Error(`save: ${await page.textContent("#save-status")}`);
      return s === "ok";
    }, { what: "saved" });
    assert.ok(fs.existsSync(path.join(mapsDir, `${NEW_MAP}.json`)), "the file is in --maps-dir");
    assert.equal(await page.$eval("#dirty", (e) => e.hidden), true, "saved: nothing unsaved");
    const v1 = JSON.parse(fs.readFileSync(path.join(mapsDir, `${NEW_MAP}.json`), "utf8")).version;
    // The second save is refused with a 409 on purpose: that one error is expected here.
    await browser.expecting(/status of 409/, async () => {
      await page.click('[data-testid="save"]');
      await page.waitForSelector("#overwrite-bar", { state: "visible" });
    }, { count: 1 });
    await page.click('[data-testid="overwrite"]');
    await until(async () => (await page.$eval("#save-status", (e) => e.dataset.state)) === "ok", { what: "overwritten" });
    const saved = JSON.parse(fs.readFileSync(path.join(mapsDir, `${NEW_MAP}.json`), "utf8"));
    assert.equal(saved.version, v1 + 1, "version bumped on overwrite");
    assert.equal(saved.zones.features.length, 2);
    assert.equal(saved.cell_m, 70);
    const options = await page.$$eval("#open-select option", (o) => o.map((x) => x.value));
    assert.ok(options.includes(NEW_MAP), `listed: ${options}`);
  });

  test("path preview on the saved map goes around the band", async () => {
    await page.click('[data-testid="pick-start-goal"]');
    const box = await page.$eval("#map", (e) => { const r = e.getBoundingClientRect(); return { x: r.x, y: r.y }; });
    const pts = await page.evaluate((ll) => ll.map((p) => window.maptool.map.latLngToContainerPoint(p)), [ROVER, CANSAT]);
    for (const p of pts) await page.mouse.click(box.x + p.x, box.y + p.y);
    const length = await until(async () => {
      const s = await page.$eval("#plan-status", (e) => e.dataset.state);
      if (s === "error") throw new Error(`plan: ${await page.textContent("#plan-status")}`);
      const l = await page.$eval("#plan-length", (e) => e.dataset.lengthM);
      return s === "ok" && l ? Number(l) : null;
    }, { what: "a planned path" });
    // The straight line is about 980 m; around the band and the line it is longer.
    assert.ok(length > 1000 && length < 3000, `length ${length}`);
    assert.match(await page.textContent("#plan-which"), new RegExp(`maps/${NEW_MAP}\\.json`));
    await screenshot(page, "maptool-path", { fullPage: false });
  });

  test("making it the active map and resuming: the mission re-plans around the new cells", async () => {
    await page.click('[data-testid="activate"]');
    await until(async () => {
      const s = await page.$eval("#activate-status", (e) => e.dataset.state);
      if (s === "error") throw new Error(`activate: ${await page.textContent("#activate-status")}`);
      return s === "ok";
    }, { what: "activation sent" });
    // Let go again: a held rover does not plan, a running one re-plans on
    // the new map at its next tick.
    const resumed = await api(page, "POST", "mission/resume");
    assert.ok(resumed.status < 300, `mission/resume: ${JSON.stringify(resumed)}`);

    const file = (await api(page, "GET", `maps/${NEW_MAP}`)).json;
    const oldFile = (await api(page, "GET", "maps/white_lake")).json;
    const grid = gridOf(file);
    const fresh = newlyBlocked(gridOf(oldFile), grid);
    assert.ok(fresh.some((v) => v), "the new map blocks new cells");
    const oldHits = pathHits(grid, fresh, oldPath);
    // The band was drawn across the route it replaces.
    assert.ok(oldHits.length > 0, `the route before activation crosses the band: ${JSON.stringify(oldPath)}`);
    let last;
    const t = await until(async () => {
      last = await telemetry(page);
      const m = last.map;
      const named = m && (m.name === NEW_MAP || m.name === file.name);
      const p = last.planner?.path ?? [];
      return named && p.length >= 2 && pathHits(grid, grid.blocked, p).length === 0 ? last : null;
    }, { timeoutMs: 15000, everyMs: 200, what: `telemetry on ${NEW_MAP} with a path clear of its cells` })
      .catch((e) => {
        throw new Error(`${e.message}; last map ${JSON.stringify(last?.map)}, path ${JSON.stringify(last?.planner?.path)}, `
          + `hits ${JSON.stringify(pathHits(grid, grid.blocked, last?.planner?.path ?? []))}`);
      });
    assert.equal(t.map.version, file.version, "the saved version is the one running");
    // The page shows it too.
    await until(() => page.$eval("#active-map", (e, names) => names.includes(e.dataset.name), [NEW_MAP, file.name]),
      { what: "#active-map names the new map" });
    assert.notDeepEqual(t.planner.path, oldPath, "the path changed");
    console.log(`# re-planned: ${oldPath.length} -> ${t.planner.path.length} waypoints; old path crossed the new cells ${oldHits.length} time(s)`);
    await screenshot(page, "maptool-activated", { fullPage: false });
  });

  test("a zone the server refuses shows its message next to it", async () => {
    // The preview of a nameless zone is refused with a 422 on purpose: expected here only.
    let msg;
    await browser.expecting(/status of 422/, async () => {
      await page.fill('[data-testid="zone-1-name"]', "");
      msg = await until(async () => {
        const e = await page.$('[data-testid="zone-1-error"]:not([hidden])');
        return e ? e.textContent() : null;
      }, { what: "an error on zone 1's row" });
    }, { count: 1 });
    assert.match(msg, /name/);
    assert.equal(await page.$eval("#preview-status", (e) => e.dataset.state), "error");
    assert.equal(await page.$eval('[data-testid="zone-0-error"]', (e) => e.hidden), true, "zone 0 is fine");
    await screenshot(page, "maptool-zone-error", { fullPage: false });
    await page.fill('[data-testid="zone-1-name"]', "detour band");
    await until(async () => (await page.$eval("#preview-status", (e) => e.dataset.state)) === "ok", { what: "preview ok again" });
    assert.equal(await page.$eval('[data-testid="zone-1-error"]', (e) => e.hidden), true);
  });

  test("import a QGroundControl .plan and export the saved map", async () => {
    const plan = {
      fileType: "Plan", version: 1, groundStation: "QGroundControl",
      mission: { items: [], plannedHomePosition: [39.7905, -119.973, 1230], version: 2, firmwareType: 12, vehicleType: 10, cruiseSpeed: 5, hoverSpeed: 5 },
      rallyPoints: { points: [], version: 2 },
      geoFence: {
        version: 2,
        polygons: [],
        circles: [{ inclusion: false, version: 1, circle: { center: [39.7950, -119.9780], radius: 60 } }],
      },
    };
    const file = path.join(mapsDir, "fence.plan");
    fs.writeFileSync(file, JSON.stringify(plan));
    await page.setInputFiles('[data-testid="import-file"]', file);
    // A .plan carries no names or margins: the list of what is lost is accepted first.
    await page.click('[data-testid="transfer-accept"]');
    await until(async () => (await page.$$eval("#zone-list .zone-row", (r) => r.length)) === 3, { what: "an imported third zone" });
    assert.equal(await page.$eval('[data-testid="zone-2"]', (e) => e.dataset.kind), "circle");
    assert.equal(Number(await page.inputValue('[data-testid="zone-2-radius"]')), 60);
    assert.match(await page.textContent("#transfer-status"), /imported 1 zone/);
    const [download] = await Promise.all([
      page.waitForEvent("download"),
      page.click('[data-testid="export-geojson"]'),
    ]);
    const text = fs.readFileSync(await download.path(), "utf8");
    const fc = JSON.parse(text);
    assert.equal(fc.type, "FeatureCollection");
    assert.equal(fc.features.length, 2, "the saved map's zones (the import is not saved)");
    assert.match(download.suggestedFilename(), new RegExp(`^${NEW_MAP}\\.geojson$`));
  });

  test("no page errors", () => {
    assert.deepEqual(browser.errors, [], "no page errors beyond the 409 and the 422 expected when they came");
  });
});
