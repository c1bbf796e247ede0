// heading.test.mjs: the console says which heading the rover steers by. In
// the 2007 failure of a compass 90 degrees off from the start
// (scenarios/failure_compass_bias_start.toml), the panel first reads
// "compass", then, once the controller distrusts it, "GPS course (compass
// distrusted)" in the warning colour, as telemetry says.

import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import { startServer } from "./support/server.mjs";
import { openBrowser, telemetry, until } from "./support/browser.mjs";

describe("console heading source, compass 90 degrees off", () => {
  let server;
  let browser;
  let page;

  before(async () => {
    browser = await openBrowser();
    page = browser.page;
    server = await startServer({
      speed: 40,
      args: ["--scenario", "scenarios/failure_compass_bias_start.toml", "--config", "configs/all.toml", "--wait-for-start"],
    });
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
  });

  test("the panel shows the compass, then the GPS course once the compass is distrusted", async () => {
    await page.goto(server.url);
    const shown = () => page.$eval("#heading-source", (e) => ({ text: e.textContent, source: e.dataset.source }));
    const first = await until(async () => {
      const s = await shown();
      return s.source ? s : null;
    }, { timeoutMs: 30000, what: "a heading source on the panel" });
    assert.equal(first.source, "compass", `first shown: ${first.text}`);
    assert.match(first.text, /^compass, offset/);
    // Every change of the panel's heading line is kept in the page, so a
    // short spell of distrust between two polls is not missed; the mission
    // starts only once the page watches (the spell comes about 30 mission
    // seconds in and lasts about 15: under a second here).
    await page.evaluate(() => {
      const e = document.getElementById("heading-source");
      window.headingSeen = [];
      new MutationObserver(() => {
        window.headingSeen.push({ text: e.textContent, source: e.dataset.source });
      }).observe(e, { attributes: true, childList: true, characterData: true, subtree: true });
    });
    await page.click("#btn-start");
    // The long game drives out toward the descent's forecast landing from
    // the start: the course disagrees within a few windows of 5 s.
    const distrusted = await until(
      () => page.evaluate(() => window.headingSeen.find((s) => s.source === "gps_course") ?? null),
      { timeoutMs: 120000, what: "the GPS course as heading source" },
    );
    assert.match(distrusted.text, /^GPS course \(compass distrusted\)/);
    const t = await telemetry(page);
    assert.ok(["gps_course", "compass"].includes(t.heading.source), JSON.stringify(t.heading));
    // The warning style follows the attribute the page sets.
    const styled = await page.evaluate(() => {
      const e = document.getElementById("heading-source");
      const was = e.dataset.source;
      e.dataset.source = "gps_course";
      const w = getComputedStyle(e).fontWeight;
      e.dataset.source = was;
      return w;
    });
    assert.equal(styled, "600", "the GPS course is shown as a warning");
  });
});
