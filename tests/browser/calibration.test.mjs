// calibration.test.mjs: the blob calibration page against a running
// simulation of the calibration bench (scenarios/calibration.toml: the
// parachute 15 m ahead, configs/blob.toml, held by --wait-for-start, in real
// time). The console links to the page; the live view and the mask stream;
// the running settings are saved as a profile; dragging the sample patch
// off the fabric makes the rover fall back to the reference (the patch no
// longer looks like it), sampling the playa there makes the mask swallow
// the ground; activating the saved profile brings the parachute back; a bad
// value is refused by field. Steps share one server and one page, in order;
// the server is killed by pid at the end, also on failure.

import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { startServer } from "./support/server.mjs";
import { openBrowser, screenshot, telemetry, until } from "./support/browser.mjs";

/** The page's latest detection numbers: revision, mask pixels, blob rows, fallback. */
function shown(page) {
  return page.evaluate(() => ({
    revision: Number(document.body.dataset.revision),
    detectionRevision: Number(document.body.dataset.detectionRevision),
    mask: Number(document.getElementById("mask-pixels").dataset.count || "0"),
    blobs: document.querySelectorAll("#blobs tbody tr").length,
    patchState: document.getElementById("patch-state").dataset.state,
    profile: document.getElementById("active-profile").dataset.name,
  }));
}

/** Fraction of bright pixels in the mask view, read back from a canvas. */
function maskImageFraction(page) {
  return page.evaluate(() => {
    const img = document.getElementById("mask");
    if (!img.naturalWidth) return -1;
    const c = document.createElement("canvas");
    c.width = 160;
    c.height = 120;
    const g = c.getContext("2d");
    g.drawImage(img, 0, 0, c.width, c.height);
    const px = g.getImageData(0, 0, c.width, c.height).data;
    let bright = 0;
    for (let i = 0; i < px.length; i += 4) if (px[i] > 128) bright += 1;
    return bright / (c.width * c.height);
  });
}

/** Waits for a detection made with calibration `revision` or later. */
async function detectionAt(page, revision, what) {
  return until(async () => {
    const s = await shown(page);
    return s.detectionRevision >= revision ? s : null;
  }, { timeoutMs: 15000, what });
}

describe("blob calibration page", () => {
  let server;
  let browser;
  let page;
  let calDir;
  let m0;
  let patch0;

  before(async () => {
    calDir = fs.mkdtempSync(path.join(os.tmpdir(), "comeback-calibration-"));
    browser = await openBrowser();
    page = browser.page;
    server = await startServer({
      speed: 1,
      args: ["--scenario", "scenarios/calibration.toml", "--config", "configs/blob.toml",
        "--wait-for-start", "--calibration-dir", calDir],
    });
  });

  after(async () => {
    if (page) await screenshot(page, "calibration-final", { fullPage: false }).catch(() => {});
    await browser?.close();
    await server?.stop();
    if (calDir) fs.rmSync(calDir, { recursive: true, force: true });
  });

  test("the console links to the page, which shows the live view, the mask and the blobs", async () => {
    await page.goto(server.url);
    const href = await page.getAttribute("#link-calibration", "href");
    assert.equal(href, "calibration.html");
    await page.goto(new URL(href, server.base).href, { waitUntil: "domcontentloaded" });
    await until(() => page.evaluate(() => document.body.dataset.ready === "true"), { what: "page ready" });
    assert.equal(await page.$eval("#needs-token", (e) => e.hidden), true);
    assert.equal(await page.$eval("#no-camera", (e) => e.hidden), true);
    await until(() => page.evaluate(() => document.getElementById("live").naturalWidth === 640
      && document.getElementById("mask").naturalWidth === 640), { timeoutMs: 15000, what: "both streams showing frames" });
    const s = await until(async () => {
      const v = await shown(page);
      return v.mask > 0 && v.blobs > 0 ? v : null;
    }, { timeoutMs: 15000, what: "a mask and a blob" });
    assert.equal(s.patchState, "live", "the live patch is used");
    assert.equal(s.revision, 0);
    m0 = s.mask;
    patch0 = await page.$eval("#patch-box", (e) => ({ x: Number(e.dataset.x), y: Number(e.dataset.y) }));
    assert.deepEqual(patch0, { x: 560, y: 400 });
    // The simulated camera has no controls: they are shown disabled, and why.
    assert.equal(await page.isDisabled('[data-field="camera.gain"]'), true);
    assert.match(await page.textContent("#camera-note"), /no gain, exposure, white balance lock control/);
    const mf = await maskImageFraction(page);
    assert.ok(mf >= 0 && mf < 0.05, `the mask view is mostly black: ${mf}`);
    await screenshot(page, "calibration-live", { fullPage: false });
  });

  test("the running settings are saved as a profile, and replaced only when asked", async () => {
    await page.fill('[data-testid="profile-name"]', "noon");
    await page.click('[data-testid="save-profile"]');
    await until(async () => /saved calibration\/noon\.toml/.test(await page.textContent("#profile-status")),
      { what: "saved" });
    assert.ok(fs.existsSync(path.join(calDir, "noon.toml")), "the file is there");
    assert.deepEqual(await page.$$eval("#profile-select option", (o) => o.map((x) => x.value)), ["noon"]);
    // The second save is refused with a 409 on purpose: that one error is expected here.
    await browser.expecting(/status of 409/, async () => {
      await page.click('[data-testid="save-profile"]');
      await until(() => page.isVisible("#overwrite-bar"), { what: "the overwrite question" });
    }, { count: 1 });
    await page.click('[data-testid="overwrite"]');
    await until(async () => /replaced/.test(await page.textContent("#profile-status")), { what: "replaced" });
  });

  test("the patch dragged onto the playa is rejected; sampled there, the mask swallows the ground", async () => {
    const box = await page.$eval("#patch-box", (e) => {
      const r = e.getBoundingClientRect();
      return { x: r.x + r.width / 2, y: r.y + r.height / 2 };
    });
    await page.mouse.move(box.x, box.y);
    await page.mouse.down();
    for (let k = 1; k <= 10; k += 1) await page.mouse.move(box.x - 40 * k, box.y - 5 * k);
    await page.mouse.up();
    const moved = await until(async () => {
      const s = await shown(page);
      return s.revision >= 1 ? s : null;
    }, { what: "the moved patch applied" });
    assert.equal(moved.revision, 1);
    const x = Number(await page.inputValue('[data-field="vision.patch.x"]'));
    assert.ok(x < 200, `patch x ${x}`);
    // The patch now shows playa, not the fabric: the reference is used.
    await until(async () => {
      const s = await detectionAt(page, 1, "a frame with the moved patch");
      return s.patchState === "fallback";
    }, { timeoutMs: 15000, what: "the moved patch rejected" });
    await screenshot(page, "calibration-moved", { fullPage: false });

    await page.click('[data-testid="sample"]');
    await until(async () => (await shown(page)).revision >= 2, { what: "the sample applied" });
    const s = await until(async () => {
      const v = await detectionAt(page, 2, "a frame with the new reference");
      return v.mask > 50 * m0 ? v : null;
    }, { timeoutMs: 15000, what: "the mask covering the playa" });
    assert.equal(s.patchState, "live");
    await until(async () => (await maskImageFraction(page)) > 0.3, { timeoutMs: 15000, what: "the mask view turning white" });
    await screenshot(page, "calibration-sampled", { fullPage: false });
  });

  test("activating the saved profile brings the parachute back", async () => {
    await page.selectOption('[data-testid="profile-select"]', "noon");
    await page.click('[data-testid="activate"]');
    await until(async () => (await shown(page)).profile === "noon", { what: "noon active" });
    const s = await until(async () => {
      const v = await detectionAt(page, 3, "a frame with the profile");
      return v.mask < 3 * m0 && v.blobs > 0 ? v : null;
    }, { timeoutMs: 15000, what: "the parachute's mask again" });
    assert.equal(s.patchState, "live");
    const p = await page.$eval("#patch-box", (e) => ({ x: Number(e.dataset.x), y: Number(e.dataset.y) }));
    assert.deepEqual(p, patch0);
    await until(async () => {
      const mf = await maskImageFraction(page);
      return mf >= 0 && mf < 0.05;
    }, { timeoutMs: 15000, what: "the mask view dark again" });
  });

  test("a bad value is refused by field and changes nothing", async () => {
    const before = (await shown(page)).revision;
    // The refusal is a 422 on purpose: that one error is expected here.
    await browser.expecting(/status of 422/, async () => {
      await page.fill('[data-testid="min-area"]', "0");
      await page.press('[data-testid="min-area"]', "Tab");
      await until(async () => (await page.$eval("#apply-status", (e) => e.dataset.state)) === "error",
        { what: "the refusal" });
    }, { count: 1 });
    assert.match(await page.textContent("#apply-status"), /vision\.min_area/);
    assert.equal(await page.$eval('[data-testid="min-area"]', (e) => e.classList.contains("invalid")), true);
    assert.equal((await shown(page)).revision, before);
    const cal = await page.evaluate(async () => (await fetch("api/calibration")).json());
    assert.equal(cal.revision, before);
    assert.equal(cal.profile, "noon");
  });

  test("every tick overrun is named in the run log; no page errors", async (ctx) => {
    const t = await telemetry(page);
    assert.equal(t.vision.profile, "noon");
    // In real time on a shared machine the overrun count measures the
    // machine: it is printed, not bounded. What must hold is that the run
    // log names every overrun counted so far (the log may lag a moment).
    await until(() => page.evaluate(async () => {
      const { runs } = await (await fetch("api/runs")).json();
      const text = await (await fetch(`api/runs/${runs[0].id}/log.jsonl`)).text();
      return text.split("\n").filter((l) => l.includes("tick overran")).length;
    }).then((n) => n >= t.tick_overruns), { what: `the run log to name all ${t.tick_overruns} tick overruns` });
    ctx.diagnostic(`tick overruns in real time: ${t.tick_overruns} by t=${t.t} s`);
    assert.deepEqual(browser.errors, [], "no page errors beyond the 409 and the 422 expected when they came");
  });
});
