// browser.mjs: Debian's Chromium driven by playwright-core (playwright's own
// browser download cannot work here), in a fresh profile each time.

import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { chromium } from "playwright-core";

export const CHROMIUM = process.env.CHROMIUM ?? "/usr/lib/chromium/chromium";
export const SCREENSHOTS = path.resolve(path.dirname(new URL(import.meta.url).pathname), "../screenshots");

const ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
  "--disable-background-networking", "--disable-component-update", "--disable-sync"];

/**
 * {context, page, errors, expecting(pattern, fn, {count}), close()}; errors
 * collects page errors and console errors, except those `expecting` sets
 * aside while its `fn` runs.
 */
export async function openBrowser() {
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), "comeback-chromium-"));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    args: ARGS,
    headless: true,
    viewport: { width: 1400, height: 1000 },
  });
  const page = context.pages()[0] ?? await context.newPage();
  const errors = [];
  // Windows in which some errors are expected: {pattern, seen}.
  const windows = [];
  const record = (msg) => {
    const w = windows.find((x) => x.pattern.test(msg));
    if (w) w.seen.push(msg);
    else errors.push(msg);
  };
  page.on("pageerror", (e) => record(`pageerror: ${e.message}`));
  page.on("console", (m) => { if (m.type() === "error") record(`console: ${m.text()}`); });
  return {
    context,
    page,
    errors,
    /**
     * Runs fn() with errors matching `pattern` expected: they are returned,
     * not collected. With `count`, waits (after fn) until that many came,
     * so an expected error that never happens fails too.
     */
    async expecting(pattern, fn, { count = 0, what = `${count} page error(s) matching ${pattern}` } = {}) {
      const w = { pattern, seen: [] };
      windows.push(w);
      try {
        await fn();
        if (count > 0) await until(() => w.seen.length >= count, { timeoutMs: 5000, everyMs: 50, what });
      } finally {
        windows.splice(windows.indexOf(w), 1);
      }
      return w.seen;
    },
    async close() {
      await context.close().catch(() => {});
      fs.rmSync(profile, { recursive: true, force: true });
    },
  };
}

/** Saves screenshots/NAME.png (full page unless told otherwise), scrolled to the top. */
export async function screenshot(page, name, { fullPage = true } = {}) {
  fs.mkdirSync(SCREENSHOTS, { recursive: true });
  const file = path.join(SCREENSHOTS, `${name}.png`);
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: file, fullPage });
  return file;
}

/**
 * Polls fn() until it returns a truthy value; throws naming `what` after
 * timeoutMs. `what` may be a function, called then, so the message can say
 * what was seen instead (the last text of an element, say).
 */
export async function until(fn, { timeoutMs = 10000, everyMs = 100, what = "condition" } = {}) {
  const end = Date.now() + timeoutMs;
  let last;
  for (;;) {
    last = await fn();
    if (last) return last;
    if (Date.now() > end) {
      const named = typeof what === "function" ? await what() : what;
      throw new Error(`timed out waiting for ${named} (${timeoutMs} ms)`);
    }
    await new Promise((r) => setTimeout(r, everyMs));
  }
}

/** GET /api/telemetry from inside the page (its cookie). */
export function telemetry(page) {
  return page.evaluate(async () => (await fetch("api/telemetry")).json());
}
