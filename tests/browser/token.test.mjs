// token.test.mjs: without the cookie the console says how to get in, and
// its token box leads to the working console.

import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import { startServer } from "./support/server.mjs";
import { openBrowser, screenshot, until } from "./support/browser.mjs";

describe("console without a token", () => {
  let server;
  let browser;

  before(async () => {
    server = await startServer({ speed: 5 });
    browser = await openBrowser();
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
  });

  test("shows the needs-token message, and the token box opens the console", async () => {
    const { page } = browser;
    await page.goto(`${server.base}/`);
    await page.waitForSelector("#needs-token:not([hidden])", { timeout: 10000 });
    const text = await page.textContent("#needs-token");
    assert.match(text, /open the console link printed by comeback \(with \?token=\.\.\.\)/i);
    assert.ok(await page.isVisible("#token-input"));
    await screenshot(page, "needs-token");
    // The API really refuses without the cookie.
    const status = await page.evaluate(async () => (await fetch("api/telemetry")).status);
    assert.equal(status, 401);

    await page.fill("#token-input", server.token);
    await page.click("#token-submit");
    await until(() => page.$eval("#conn-state", (e) => e.dataset.state === "connected").catch(() => false),
      { what: "connected after entering the token" });
    assert.equal(await page.$eval("#needs-token", (e) => e.hidden), true);
    assert.equal(new URL(page.url()).search, "");
  });
});
