// reconnect.test.mjs: the server goes away and comes back on the same
// address: the connection state shows it (connected -> reconnecting or
// offline -> connected) and the log subscription is sent again.

import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import { startServer } from "./support/server.mjs";
import { openBrowser, screenshot, until } from "./support/browser.mjs";

const TOKEN = "reconnect-test-token-0123456789";

describe("WebSocket reconnect", () => {
  let first;
  let second;
  let browser;

  before(async () => {
    first = await startServer({ speed: 5, token: TOKEN });
    browser = await openBrowser();
  });

  after(async () => {
    await browser?.close();
    await first?.stop();
    await second?.stop();
  });

  test("shows the lost link and resubscribes after the server returns", async () => {
    const { page } = browser;
    const state = () => page.$eval("#conn-state", (e) => e.dataset.state);
    await page.goto(first.url);
    await until(async () => (await state()) === "connected", { what: "connected" });
    await page.selectOption("#log-level", "debug");
    await until(() => page.$$eval("#log-view .log-line", (l) => l.length > 0), { what: "debug log lines" });

    // While the server is away, and only then, failed connections and
    // loads are expected.
    const outage = await browser.expecting(/WebSocket|ERR_CONNECTION_REFUSED|Failed to load resource/, async () => {
      await first.stop();
      await until(async () => ["reconnecting", "offline"].includes(await state()), { what: "reconnecting" });
      await screenshot(page, "reconnecting");

      second = await startServer({ speed: 5, token: TOKEN, bind: `127.0.0.1:${first.port}` });
      await page.$eval("#log-view", (v) => { v.textContent = ""; });
      await until(async () => (await state()) === "connected", { timeoutMs: 20000, what: "connected again" });
    });
    console.log(`# ${outage.length} error(s) during the outage, as expected: ${outage.join(" | ")}`);
    // Only a re-sent subscription brings log records (debug ones included).
    await until(() => page.$$eval('#log-view .log-line[data-level="debug"]', (l) => l.length > 0),
      { what: "debug log lines after the reconnect" });
    assert.deepEqual(browser.errors, [], "no page errors outside the outage");
  });
});
