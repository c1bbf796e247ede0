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

/** {context, page, errors, close()}; errors collects page errors and console errors. */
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
  page.on("pageerror", (e) => errors.push(`pageerror: ${e.message}`));
  page.on("console", (m) => { if (m.type() === "error") errors.push(`console: ${m.text()}`); });
  return {
    context,
    page,
    errors,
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

/** Polls fn() until it returns a truthy value; throws with what() after timeoutMs. */
export async function until(fn, { timeoutMs = 10000, everyMs = 100, what = "condition" } = {}) {
  const end = Date.now() + timeoutMs;
  let last;
  for (;;) {
    last = await fn();
    if (last) return last;
    if (Date.now() > end) throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}`);
    await new Promise((r) => setTimeout(r, everyMs));
  }
}

/** GET /api/telemetry from inside the page (its cookie). */
export function telemetry(page) {
  return page.evaluate(async () => (await fetch("api/telemetry")).json());
}
