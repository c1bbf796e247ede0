// theme.test.mjs: the high-contrast theme, for a screen in the sun. On each
// page: the toggle turns it on and it is remembered (a reload keeps it, on
// every page); every visible text's computed colour against the background
// composited behind it meets WCAG AA (4.5:1); every control is at least
// 44 px tall and wide (a checkbox counts by its label).

import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import { startServer } from "./support/server.mjs";
import { openBrowser, screenshot } from "./support/browser.mjs";

const PAGES = [
  { name: "console", path: "/", ready: "#status-line[data-code]:not([data-code=''])" },
  { name: "maptool", path: "/map-tool.html", ready: "body[data-ready='true']" },
  { name: "calibration", path: "/calibration.html", ready: "#frame-index" },
];

/** [{text, ratio, fg, bg}] for every visible text below 4.5:1. */
function lowContrast(page) {
  return page.evaluate(() => {
    const parse = (c) => {
      const m = c.match(/rgba?\(([^)]+)\)/);
      if (!m) return null;
      const [r, g, b, a = 1] = m[1].split(/[ ,/]+/).filter(Boolean).map(Number);
      return { r, g, b, a };
    };
    const over = (top, under) => ({
      r: top.r * top.a + under.r * (1 - top.a),
      g: top.g * top.a + under.g * (1 - top.a),
      b: top.b * top.a + under.b * (1 - top.a),
      a: 1,
    });
    const lum = ({ r, g, b }) => {
      const f = (v) => { const s = v / 255; return s <= 0.03928 ? s / 12.92 : ((s + 0.055) / 1.055) ** 2.4; };
      return 0.2126 * f(r) + 0.7152 * f(g) + 0.0722 * f(b);
    };
    // The background behind an element: its own and its ancestors', composited.
    const background = (el) => {
      const layers = [];
      for (let e = el; e; e = e.parentElement) {
        const c = parse(getComputedStyle(e).backgroundColor);
        if (c && c.a > 0) {
          layers.push(c);
          if (c.a >= 1) break;
        }
      }
      let bg = { r: 255, g: 255, b: 255, a: 1 };
      for (const c of layers.reverse()) bg = over(c, bg);
      return bg;
    };
    const bad = [];
    const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
    const seen = new Set();
    for (let n = walker.nextNode(); n; n = walker.nextNode()) {
      const el = n.parentElement;
      if (!el || seen.has(el) || !n.textContent.trim()) continue;
      seen.add(el);
      if (el.closest("option, script, style, svg, canvas")) continue;
      if (!el.checkVisibility({ visibilityProperty: true, opacityProperty: true })) continue;
      const r = el.getBoundingClientRect();
      if (r.width < 1 || r.height < 1) continue;
      const cs = getComputedStyle(el);
      let opacity = 1;
      for (let e = el; e; e = e.parentElement) opacity *= Number(getComputedStyle(e).opacity);
      const fg0 = parse(cs.color);
      const bg = background(el);
      const fg = over({ ...fg0, a: fg0.a * opacity }, bg);
      const [l1, l2] = [lum(fg), lum(bg)].sort((a, b) => b - a);
      const ratio = (l1 + 0.05) / (l2 + 0.05);
      if (ratio < 4.5) bad.push({ text: n.textContent.trim().slice(0, 40), id: el.id || el.className, ratio: Number(ratio.toFixed(2)), fg: cs.color, bg: `rgb(${bg.r.toFixed(0)}, ${bg.g.toFixed(0)}, ${bg.b.toFixed(0)})` });
    }
    return bad;
  });
}

/** Controls smaller than 44 x 44 px (checkboxes by their label). */
function smallTargets(page) {
  return page.evaluate(() => {
    const out = [];
    for (const el of document.querySelectorAll("button, select, input, #topbar a")) {
      if (!el.checkVisibility({ visibilityProperty: true, opacityProperty: true })) continue;
      if (el.type === "hidden" || el.type === "file" || el.type === "range") continue;
      const target = el.type === "checkbox" || el.type === "radio" ? el.closest("label") ?? el : el;
      const r = target.getBoundingClientRect();
      if (r.width < 1 || r.height < 1) continue;
      if (r.height < 43.5 || r.width < 43.5) out.push(`${el.id || el.dataset.testid || el.textContent.trim().slice(0, 16)}: ${r.width.toFixed(0)}x${r.height.toFixed(0)}`);
    }
    return out;
  });
}

describe("high-contrast theme", () => {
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

  test("the toggle turns it on and every page remembers it", async () => {
    await page.waitForSelector("#theme-toggle");
    assert.equal(await page.getAttribute("#theme-toggle", "aria-pressed"), "false");
    await page.click("#theme-toggle");
    assert.equal(await page.evaluate(() => document.documentElement.classList.contains("hc")), true);
    await page.reload();
    await page.waitForSelector("#theme-toggle");
    assert.equal(await page.getAttribute("#theme-toggle", "aria-pressed"), "true", "remembered over a reload");
  });

  for (const p of PAGES) {
    test(`${p.name}: every text meets 4.5:1 and every control is 44 px`, async () => {
      await page.goto(`${server.base}${p.path}`);
      await page.waitForSelector(p.ready, { state: "attached" });
      await page.waitForTimeout(1500);
      assert.equal(await page.evaluate(() => document.documentElement.classList.contains("hc")), true, "remembered on this page");
      await screenshot(page, `${p.name}-high-contrast`, { fullPage: false });
      assert.deepEqual(await lowContrast(page), [], "texts below WCAG AA 4.5:1");
      assert.deepEqual(await smallTargets(page), [], "controls below 44 px");
    });
  }

  test("the normal theme is back with the toggle", async () => {
    await page.goto(server.url.replace(/\?.*$/, ""));
    await page.click("#theme-toggle");
    assert.equal(await page.evaluate(() => document.documentElement.classList.contains("hc")), false);
    assert.deepEqual(browser.errors.filter((e) => !/status of 4\d\d/.test(e)), []);
  });
});
