// pages.test.mjs: every page carries the same E-STOP (button with its
// "key: Esc" hint, the Escape key, a latched banner with Clear), and on a
// phone (390 x 844) nothing covers the map or another control. Screenshots
// of each page at laptop and phone size go to screenshots/. One server: the
// default demo, held by --wait-for-start so the pages are looked at calmly.

import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import { startServer } from "./support/server.mjs";
import { openBrowser, screenshot, telemetry, until } from "./support/browser.mjs";

const PAGES = [
  { name: "console", path: "/", ready: "#status-line[data-code]:not([data-code=''])" },
  { name: "maptool", path: "/map-tool.html", ready: "body[data-ready='true']" },
  { name: "calibration", path: "/calibration.html", ready: "#frame-index" },
];
const PHONE = { width: 390, height: 844 };
const LAPTOP = { width: 1400, height: 1000 };

/** Controls in view (below the E-STOP bar) whose centre is covered by something that is not them. */
function coveredControls(page) {
  return page.evaluate(() => {
    // The fixed E-STOP bar's bottom: content scrolled above it is out of view, as under any fixed header.
    const bar = document.getElementById("estop").getBoundingClientRect();
    const top = bar.top <= 0 && bar.width >= innerWidth - 1 ? bar.bottom : 0;
    const sel = "button, input, select, a[href], .chip, label";
    const out = [];
    for (const el of document.querySelectorAll(sel)) {
      if (!el.checkVisibility?.({ visibilityProperty: true, opacityProperty: true })) continue;
      const r = el.getBoundingClientRect();
      if (r.width < 1 || r.height < 1) continue;
      const cx = r.left + r.width / 2;
      const cy = r.top + r.height / 2;
      if (el.id === "estop" || el.closest("#estop")) continue;
      if (r.top < top || cx < 0 || cy < 0 || cx >= innerWidth || cy >= innerHeight) continue;
      const hit = document.elementFromPoint(cx, cy);
      if (!hit || hit === el || el.contains(hit) || hit.contains(el) || hit.closest("label") === el.closest("label")) continue;
      out.push(`${el.tagName.toLowerCase()}#${el.id || el.className || el.textContent.trim().slice(0, 20)} under ${hit.tagName.toLowerCase()}#${hit.id || hit.className}`);
    }
    return out;
  });
}

/** Pairs of controls in view whose boxes overlap (neither inside the other); the E-STOP bar counts as one. */
function overlappingControls(page) {
  return page.evaluate(() => {
    // The fixed E-STOP bar's bottom: content scrolled above it is out of view, as under any fixed header.
    const bar = document.getElementById("estop").getBoundingClientRect();
    const top = bar.top <= 0 && bar.width >= innerWidth - 1 ? bar.bottom : 0;
    const els = [...document.querySelectorAll("button, select, input:not([type=hidden]), a[href], .chip")]
      .filter((e) => e.checkVisibility?.({ visibilityProperty: true, opacityProperty: true }))
      .map((e) => ({ e, r: e.getBoundingClientRect() }))
      .filter(({ e, r }) => r.width >= 1 && r.height >= 1 && (e.id === "estop" || r.top >= top) && r.top < innerHeight && r.right > 0 && r.left < innerWidth);
    const out = [];
    for (let i = 0; i < els.length; i += 1) {
      for (let j = i + 1; j < els.length; j += 1) {
        const a = els[i];
        const b = els[j];
        if (a.e.contains(b.e) || b.e.contains(a.e)) continue;
        const w = Math.min(a.r.right, b.r.right) - Math.max(a.r.left, b.r.left);
        const h = Math.min(a.r.bottom, b.r.bottom) - Math.max(a.r.top, b.r.top);
        if (w > 1 && h > 1) out.push(`${a.e.id || a.e.textContent.trim().slice(0, 16)} / ${b.e.id || b.e.textContent.trim().slice(0, 16)}`);
      }
    }
    return out;
  });
}

describe("every page: the E-STOP, and a phone layout", () => {
  let server;
  let browser;
  let page;

  before(async () => {
    browser = await openBrowser();
    page = browser.page;
    server = await startServer({ speed: 20, args: ["--wait-for-start"] });
    await page.goto(server.url);
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
  });

  for (const p of PAGES) {
    test(`${p.name}: Escape latches the E-STOP, the banner shows it, Clear releases it`, async () => {
      await page.setViewportSize(LAPTOP);
      await page.goto(`${server.base}${p.path}`);
      await page.waitForSelector(p.ready, { state: "attached" });
      await page.waitForSelector("#estop", { state: "visible" });
      assert.match(await page.textContent("#estop-hint"), /key: Esc/);
      assert.equal(await page.$eval("#estop-banner", (e) => e.hidden), true, "no banner while clear");
      await screenshot(page, `${p.name}-laptop`, { fullPage: false });
      await page.keyboard.press("Escape");
      await until(async () => (await telemetry(page)).estop === true, { what: `estop latched from ${p.name}` });
      await page.waitForSelector("#estop-banner", { state: "visible", timeout: 5000 });
      assert.match(await page.textContent("#estop-banner"), /E-STOP LATCHED/);
      assert.equal(await page.$eval("#estop", (e) => e.dataset.latched), "true");
      await screenshot(page, `${p.name}-laptop-estop`, { fullPage: false });
      await page.click("#estop-banner-clear");
      await until(async () => (await telemetry(page)).estop === false, { what: `estop cleared from ${p.name}` });
      await page.waitForSelector("#estop-banner", { state: "hidden", timeout: 5000 });
    });
  }

  for (const p of PAGES) {
    test(`${p.name} on a phone: nothing covers a control or the map`, async () => {
      await page.setViewportSize(PHONE);
      await page.goto(`${server.base}${p.path}`);
      // Clear, so the latched banner of an earlier step is not in the way.
      await page.evaluate(() => fetch("api/estop/clear", { method: "POST", headers: { "Content-Type": "application/json" }, body: "{}" }));
      await page.waitForSelector("#estop-banner", { state: "hidden" });
      await page.waitForSelector(p.ready, { state: "attached" });
      await page.waitForTimeout(300);
      await screenshot(page, `${p.name}-phone`, { fullPage: false });
      await screenshot(page, `${p.name}-phone-full`);
      const estop = await page.$eval("#estop", (e) => { const r = e.getBoundingClientRect(); return { top: r.top, h: r.height, w: r.width }; });
      assert.ok(estop.top >= 0 && estop.h >= 44 && estop.w >= 300, `E-STOP bar on screen: ${JSON.stringify(estop)}`);
      // Scroll through the page: at every position no control is covered.
      const height = await page.evaluate(() => document.documentElement.scrollHeight);
      for (let y = 0; y < height; y += PHONE.height / 2) {
        await page.evaluate((top) => window.scrollTo(0, top), y);
        assert.deepEqual(await coveredControls(page), [], `covered at scroll ${y}`);
        assert.deepEqual(await overlappingControls(page), [], `overlapping at scroll ${y}`);
      }
      if (p.name !== "calibration") {
        await page.$eval("#map", (e) => e.scrollIntoView({ block: "center" }));
        const share = await page.evaluate(() => {
          const map = document.getElementById("map");
          const r = map.getBoundingClientRect();
          let free = 0;
          let all = 0;
          for (let i = 0; i < 30; i += 1) {
            for (let j = 0; j < 30; j += 1) {
              const x = r.left + ((i + 0.5) * r.width) / 30;
              const y = r.top + ((j + 0.5) * r.height) / 30;
              all += 1;
              if (y < 0 || y >= innerHeight) continue;
              const hit = document.elementFromPoint(x, y);
              if (hit && map.contains(hit) && !hit.closest(".leaflet-control-container")) free += 1;
            }
          }
          return free / all;
        });
        assert.ok(share >= 0.8, `visible map area ${(share * 100).toFixed(0)} % of its box`);
      }
      if (p.name === "console") {
        // The layer toggles fold on a phone and open on a tap.
        assert.equal(await page.getAttribute("#map-toggles-head", "aria-expanded"), "false");
        await page.click("#map-toggles-head");
        assert.equal(await page.isVisible("#toggle-zones"), true);
        await page.click("#map-toggles-head");
        // The precondition chips are not under the E-STOP.
        await page.$eval("#preconditions", (e) => e.scrollIntoView({ block: "start" }));
        assert.deepEqual(await coveredControls(page), [], "chips uncovered");
      }
    });
  }

  test("calibration works in the default demo (it has the camera)", async () => {
    await page.setViewportSize(LAPTOP);
    await page.goto(`${server.base}/calibration.html`);
    await until(async () => /\d/.test(await page.textContent("#frame-index")), { timeoutMs: 20000, what: "a camera frame" });
    assert.equal(await page.$eval("#no-camera", (e) => e.hidden), true);
    assert.deepEqual(browser.errors.filter((e) => !/status of 4\d\d/.test(e)), []);
  });
});
