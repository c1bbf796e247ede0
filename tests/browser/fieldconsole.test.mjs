// fieldconsole.test.mjs: what a field team reads off the console during the
// default demo (the complete mission, configs/all.toml): the status line
// in words from "waiting for the beacon" to "returning to the flag",
// positions (lat/lon, UTM, degrees-minutes, copied to the clipboard),
// the measure tool against an independent UTM distance, centre-on, the
// mission's progress (phases, time limit, path left, ETA), tick overruns
// beside the period, log fields with units and folded repeats, and the
// shared E-STOP by the Escape key. Steps share one server and one page.

import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import { startServer } from "./support/server.mjs";
import { openBrowser, screenshot, telemetry, until } from "./support/browser.mjs";
import { toUtm } from "../../web/shared/utm.js";

const SPEED = Number(process.env.COMEBACK_TEST_SPEED ?? 20);
const mission = (s) => Math.ceil((s / SPEED) * 1000 * 1.5) + 10000;
// White Lake: the start and the CanSat landing area (maps/README.md).
const A = [39.7905, -119.973];
const B = [39.7975, -119.966];

/** Distance by another method than the page's haversine: UTM grid metres (zone 11) over the point scale factor. */
function utmDistance(a, b) {
  const ua = toUtm(a[0], a[1], 11, "S");
  const ub = toUtm(b[0], b[1], 11, "S");
  const grid = Math.hypot(ub.easting - ua.easting, ub.northing - ua.northing);
  const mid = (ua.easting + ub.easting) / 2 - 500000;
  const k = 0.9996 * (1 + (mid * mid) / (2 * 6371000 * 6371000));
  return grid / k;
}

describe("field console: status, positions, measuring, progress", () => {
  let server;
  let browser;
  let page;

  before(async () => {
    browser = await openBrowser();
    page = browser.page;
    server = await startServer({ speed: SPEED, args: ["--wait-for-start"] });
    await browser.context.grantPermissions(["clipboard-read", "clipboard-write"], { origin: server.base });
  });

  after(async () => {
    if (page) await screenshot(page, "fieldconsole-final").catch(() => {});
    await browser?.close();
    await server?.stop();
  });

  test("the status line says it follows the descent once started", async () => {
    await page.goto(server.url);
    await until(async () => (await page.$eval("#status-line", (e) => e.dataset.code)) === "ready", { what: "status ready" });
    assert.match(await page.textContent("#status-line"), /waiting for Start/);
    // Every status the line showed, recorded in the page so a short one is not missed.
    await page.evaluate(() => {
      const el = document.getElementById("status-line");
      window.__status = [];
      new MutationObserver(() => {
        const last = window.__status[window.__status.length - 1];
        if (!last || last.code !== el.dataset.code) window.__status.push({ code: el.dataset.code, text: el.textContent });
      }).observe(el, { attributes: true, childList: true, characterData: true, subtree: true });
    });
    await page.click("#btn-start");
    // The beacon reports from the start: before it is GOOD the rover
    // drives toward where the descent is forecast to land.
    const waiting = await until(() => page.evaluate(() => window.__status.find((s) => s.code === "following_descent")),
      { timeoutMs: mission(200), what: "status following_descent" });
    assert.match(waiting.text, /^following the descent: the CanSat is forecast to land( \d+ m away)? in -?\d+ s \(beacon TENTATIVE until it is below \d+ m\)$/);
    await screenshot(page, "fieldconsole-waiting", { fullPage: false });
  });

  test("positions: lat/lon, UTM, degrees-minutes, copied to the clipboard", async () => {
    const t = await until(async () => {
      const x = await telemetry(page);
      return x.rover && Number.isFinite(x.rover.lat) ? x : null;
    }, { what: "a rover position" });
    const shown = await until(() => page.$eval("#pos-rover", (e) => (e.dataset.lat ? [Number(e.dataset.lat), Number(e.dataset.lon)] : null)),
      { what: "#pos-rover filled" });
    assert.ok(Math.abs(shown[0] - t.rover.lat) < 1e-3 && Math.abs(shown[1] - t.rover.lon) < 1e-3, `shown ${shown} vs ${t.rover.lat},${t.rover.lon}`);
    assert.match(await page.textContent("#pos-rover"), /^39\.79\d{4}, -119\.9\d{5}$/);
    assert.match(await page.textContent("#utm-rover"), /^11S \d{6} E \d{7} N$/);
    assert.match(await page.textContent("#pos-flag"), /^39\.79/);
    await page.click("#coord-format");
    await until(async () => /^39° 47\.\d{4}′ N, 119° 5\d\.\d{4}′ W$/.test(await page.textContent("#pos-rover")),
      { what: "degrees-minutes" });
    await page.click('#positions button[data-copy="rover"]');
    const copied = await until(() => page.$eval("#copy-status", (e) => e.dataset.copied ?? null), { what: "copied" });
    const clip = await page.evaluate(() => navigator.clipboard.readText());
    assert.equal(clip, copied);
    assert.match(clip, /39° 47\.\d{4}′ N, 119° 5\d\.\d{4}′ W \(UTM 11S \d{6} E \d{7} N\)/);
    await page.click("#coord-format");
    await until(async () => /^39\.79/.test(await page.textContent("#pos-rover")), { what: "back to decimal degrees" });
  });

  test("the measure tool: two known points within 0.5 %, centre on the flag", async () => {
    const map = await page.$("#map");
    await map.scrollIntoViewIfNeeded();
    // A is the south-west corner: keep it clear of the bottom-left
    // controls (the measure box itself), where a click never reaches the map.
    await page.evaluate(([a, b]) => window.comeback.map.map.fitBounds([a, b],
      { paddingBottomLeft: [300, 200], paddingTopRight: [80, 80], animate: false }), [A, B]);
    const box = await page.$eval("#map", (e) => { const r = e.getBoundingClientRect(); return { x: r.x, y: r.y }; });
    const pts = await page.evaluate((ll) => ll.map((p) => window.comeback.map.map.latLngToContainerPoint(p)), [A, B]);
    for (const p of pts) {
      const onMap = await page.evaluate(([x, y]) => {
        const hit = document.elementFromPoint(x, y);
        return !!hit && !!hit.closest("#map") && !hit.closest(".leaflet-control");
      }, [box.x + Math.round(p.x), box.y + Math.round(p.y)]);
      assert.ok(onMap, `the point at ${Math.round(p.x)},${Math.round(p.y)} of the map is under a control`);
    }
    await page.click("#measure-two");
    // In this view A lies on a drawn zone: its click must count as well.
    for (const p of pts) await page.mouse.click(box.x + Math.round(p.x), box.y + Math.round(p.y));
    const d = await until(() => page.$eval("#measure-result", (e) => (e.dataset.distanceM ? Number(e.dataset.distanceM) : null)),
      { what: "a measured distance" });
    const known = utmDistance(A, B);
    assert.ok(Math.abs(d - known) / known < 0.005, `measured ${d} m, known ${known.toFixed(2)} m`);
    const brg = Number(await page.$eval("#measure-result", (e) => e.dataset.bearingDeg));
    assert.ok(brg > 30 && brg < 45, `bearing ${brg}`);
    assert.match(await page.textContent("#measure-result"), /m at \d+°/);
    // The cursor's position is shown as it moves.
    await page.mouse.move(box.x + Math.round(pts[1].x), box.y + Math.round(pts[1].y));
    const cur = await page.$eval("#cursor-pos", (e) => [Number(e.dataset.lat), Number(e.dataset.lon)]);
    assert.ok(Math.abs(cur[0] - B[0]) < 1e-4 && Math.abs(cur[1] - B[1]) < 1e-4, `cursor ${cur}`);
    await screenshot(page, "fieldconsole-measure", { fullPage: false });

    await page.click('#positions button[data-centre="flag"]');
    const t = await telemetry(page);
    const c = await page.evaluate(() => { const x = window.comeback.map.map.getCenter(); return [x.lat, x.lng]; });
    assert.ok(utmDistance(c, t.flag) < 5, `centre ${c} vs flag ${t.flag}`);
  });

  test("progress: phases, time limit and left, path left and ETA", async () => {
    await until(async () => Number(await page.$eval("#path-left", (e) => e.dataset.m || 0)) > 0,
      { timeoutMs: mission(300), what: "a distance left along the path" });
    const left = Number(await page.$eval("#path-left", (e) => e.dataset.m));
    assert.ok(left > 5 && left < 3000, `path left ${left} m`);
    assert.equal(await page.textContent("#time-limit"), "60 min 00 s");
    assert.match(await page.textContent("#time-left"), /^5\d min \d\d s$/);
    assert.match(await page.textContent("#eta"), /(\d+ min )?\d+ s at \d+\.\d m\/s|stopped/);
    assert.ok(await page.$('#phase-timeline li[data-behavior="1"]'), "behaviour 1 in the timeline");
    assert.match(await page.textContent('#phase-timeline li[data-behavior="1"]'), /1 · long game out from \d+ s/);
    assert.match(await page.textContent("#status-line"), /path leg \d+ of \d+|straight|planning|waiting|following the descent/);
  });

  test("log fields carry units and repeats fold into one line with a count", async () => {
    await page.selectOption("#log-level", "debug");
    await page.check('[data-testid="logc-controller"]');
    const folded = await until(() => page.$$eval('#log-view .log-line[data-component="controller"]',
      (l) => l.map((x) => ({ text: x.textContent, count: Number(x.dataset.count) })).find((x) => x.count > 1 && /actuator command/.test(x.text)) ?? null),
    { what: "a folded actuator command line" });
    assert.match(folded.text, /\(×\d+\)$/);
    assert.match(folded.text, /fused_dir=-?\d+ °/);
    assert.match(folded.text, /speed=-?\d\.\d\d( |$)/);
    assert.doesNotMatch(folded.text, /\d\.\d{6,}/, "no 16-digit floats");
    await page.uncheck('[data-testid="logc-controller"]');
    await page.selectOption("#log-level", "info");
    const pre = await page.$$eval(".log-line", (l) => l.map((x) => x.textContent).filter((x) => /pre=/.test(x)));
    for (const line of pre) assert.doesNotMatch(line, /Preconditions \{/, line);
  });

  test("overruns show the slowest tick against the period, explained on hover", async () => {
    await until(async () => /worst \d+\.\d ms \/ 5\.0 ms period/.test(await page.textContent("#tick-worst")),
      { what: "worst tick beside the 5 ms period (20x)" });
    assert.match(await page.getAttribute("#tick-overruns-box", "title"), /longer than its period: 5\.0 ms/);
  });

  test("Escape latches the E-STOP, the banner shows it, its button clears it", async () => {
    assert.match(await page.textContent("#estop"), /key: Esc/);
    await page.keyboard.press("Escape");
    await until(async () => (await telemetry(page)).estop, { what: "estop latched" });
    await page.waitForSelector("#estop-banner", { state: "visible" });
    await until(async () => (await page.$eval("#status-line", (e) => e.dataset.code)) === "holding_estop", { what: "status holding_estop" });
    assert.match(await page.textContent("#status-line"), /E-STOP/);
    await screenshot(page, "fieldconsole-estop", { fullPage: false });
    await page.click("#estop-banner-clear");
    await until(async () => !(await telemetry(page)).estop, { what: "estop cleared" });
    await page.waitForSelector("#estop-banner", { state: "hidden" });
    // Clearing never restarts motion: the mission waits, paused, for Resume.
    await until(async () => (await page.textContent("#estop-note")) === "E-STOP cleared — Resume to drive",
      { what: "the banner's Clear says Resume to drive" });
    await until(async () => (await telemetry(page)).mission_state === "paused", { what: "clearing leaves the mission paused" });
    await until(() => page.isEnabled("#btn-resume"), { what: "Resume enabled once cleared" });
    await page.click("#btn-resume");
    await until(async () => (await telemetry(page)).mission_state === "running", { what: "running after Resume" });
  });

  test("after the pickup the status line says it returns to the flag", async () => {
    const back = await until(() => page.evaluate(() => window.__status.find((s) => s.code === "returning")),
      { timeoutMs: mission(1500), everyMs: 250, what: "status returning" });
    assert.match(back.text, /returning to the flag/);
    const seen = await page.evaluate(() => window.__status.map((s) => s.code));
    assert.ok(seen.includes("short_game"), `short game seen: ${seen.join(",")}`);
    await screenshot(page, "fieldconsole-returning", { fullPage: false });
    assert.deepEqual(browser.errors, [], "no page errors");
  });
});
