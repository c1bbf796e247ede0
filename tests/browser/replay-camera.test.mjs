// replay-camera.test.mjs: the camera view during a replay. A headless run
// of the default mission (the controller reads the camera on its way to
// the CanSat, so its record holds frames), replayed in the console of an
// idle server (`--wait-for-start`): scrubbed to the pickup marker and with
// the slider between two frames, the camera view shows the recorded frame
// of that time (an image that loaded, its request's t the scrubbed time,
// its frame time the one /api/runs/{id}/frame.jpg answers for that t);
// before the first frame it says there is none and asks nothing; played at
// 20x it never has two frame requests out at once; paused, it shows the
// exact frame of where the clock stopped.

import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import { execFile } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { binary, REPO, startServer } from "./support/server.mjs";
import { openBrowser, screenshot, until } from "./support/browser.mjs";

/** `comeback sim --headless` into runsDir: the finished run to replay. */
function headlessRun(runsDir) {
  return new Promise((resolve, reject) => {
    execFile(binary(), ["sim", "--headless", "--json", "--runs-dir", runsDir], { cwd: REPO, timeout: 600000 },
      (err, stdout, stderr) => {
        if (err) reject(new Error(`headless run failed: ${err.message}\n${stderr}`));
        else resolve(JSON.parse(stdout.trim().split("\n").pop()));
      });
  });
}

/** What the API answers for the frame at t: {status, frameT}. */
const frameFor = (page, id, t) => page.evaluate(async ([run, x]) => {
  // Marked, so the count of the view's own requests leaves it out.
  const r = await fetch(`api/runs/${run}/frame.jpg?t=${x}`, { headers: { "X-Test-Probe": "1" } });
  return { status: r.status, frameT: r.headers.get("X-Frame-T") };
}, [id, t]);

/** The camera view now. */
const cameraShown = (page) => page.$eval("#camera-view", (img) => ({
  hidden: img.hidden,
  state: img.dataset.state ?? "",
  t: img.dataset.t ?? null,
  frameT: img.dataset.frameT ?? null,
  complete: img.complete,
  width: img.naturalWidth,
  status: document.getElementById("camera-status").textContent,
  mode: document.getElementById("sec-camera").dataset.mode,
}));

describe("console: a replay shows the recorded camera frames", () => {
  let server;
  let browser;
  let page;
  let run;
  const runsDir = fs.mkdtempSync(path.join(os.tmpdir(), "comeback-replay-camera-"));
  // Every frame request the page makes, in order: {t, done}.
  const requests = [];
  let out = 0;
  let mostOut = 0;

  before(async () => {
    browser = await openBrowser();
    page = browser.page;
    run = await headlessRun(runsDir);
    server = await startServer({ speed: 1, args: ["--wait-for-start"], runsDir });
    // The view's frame requests, not the test's own probes.
    const isFrame = (r) => /\/api\/runs\/[^/]+\/frame\.jpg\?/.test(r.url()) && !r.headers()["x-test-probe"];
    page.on("request", (r) => {
      if (!isFrame(r)) return;
      requests.push({ t: new URL(r.url()).searchParams.get("t"), done: false });
      out += 1;
      mostOut = Math.max(mostOut, out);
    });
    const done = (r) => {
      if (!isFrame(r)) return;
      out -= 1;
    };
    page.on("requestfinished", done);
    page.on("requestfailed", done);
  });

  after(async () => {
    if (page) await screenshot(page, "replay-camera-final").catch(() => {});
    await browser?.close();
    await server?.stop();
    fs.rmSync(runsDir, { recursive: true, force: true });
  });

  test("scrubbed, the camera view shows the frame recorded for that time", async () => {
    await page.goto(server.url);
    await until(() => page.$eval("#conn-state", (e) => e.dataset.state === "connected"), { what: "#conn-state connected" });
    // Live, the camera view is hidden until asked for (watching costs the rover).
    const live = await cameraShown(page);
    assert.equal(live.mode, "live");
    assert.equal(live.hidden, true, "the live camera is not streamed unasked");

    const replayButton = `[data-testid="replay-${run.run_id}"]`;
    await page.click("#runs-refresh");
    await until(() => page.isEnabled(replayButton).catch(() => false), { what: "an enabled Replay button" });
    // The replay opens at mission time 0, before the first frame: the view
    // knows it from the run's frame extent and asks for no frame.
    await page.click(replayButton);
    await until(() => page.$eval("#replay-bar", (e) => !e.hidden && e.dataset.ready === "true"), { timeoutMs: 30000, what: "the replay loaded" });
    const extent = await page.evaluate(async (id) => (await fetch(`api/runs/${id}/frames`)).json(), run.run_id);
    assert.ok(extent.count > 1 && extent.first_t > 0, `the run recorded frames, from t ${extent.first_t}: ${JSON.stringify(extent)}`);
    const atStart = await until(async () => {
      const v = await cameraShown(page);
      return v.mode === "replay" && v.t === "0" && v.state === "none" ? v : null;
    }, { timeoutMs: 15000, what: "the camera view saying there is no frame at the start" });
    assert.match(atStart.status, /first is at/);
    assert.equal(requests.length, 0, "no frame asked for before the first");

    // The pickup marker: the camera was read on the way there.
    const acquired = Number(await page.$eval(`#replay-markers .marker[data-event="cansat_acquired"]`, (m) => m.dataset.t));
    const expected = await frameFor(page, run.run_id, acquired);
    assert.equal(expected.status, 200, `the run has a frame at or before the pickup (t ${acquired})`);
    assert.ok(Number(expected.frameT) <= acquired, `the API's frame (${expected.frameT} s) is not after t ${acquired}`);
    await page.click(`#replay-markers .marker[data-event="cansat_acquired"]`);
    const atPickup = await until(async () => {
      const c = await cameraShown(page);
      return c.state === "frame" && c.t === String(acquired) ? c : null;
    }, { timeoutMs: 15000, what: `the camera view showing the frame for t ${acquired}` });
    assert.equal(atPickup.hidden, false);
    assert.ok(atPickup.complete && atPickup.width > 0, `the image loaded: ${atPickup.width} px wide`);
    assert.equal(atPickup.frameT, expected.frameT, "the frame the API picks for that time");
    assert.equal(requests.at(-1).t, String(acquired), "the last frame request asked for the scrubbed time");
    await screenshot(page, "replay-camera-pickup", { fullPage: false });

    // The slider: another time, another frame (or the same one, if no
    // frame came between); the request's t is the slider's.
    const seek = (v) => page.$eval("#replay-slider", (e, x) => {
      e.value = String(x);
      e.dispatchEvent(new Event("input", { bubbles: true }));
    }, v);
    // Between two recorded frames: the earlier one. The frame before the
    // pickup's and the one before that, from the API.
    const previous = await frameFor(page, run.run_id, Number(expected.frameT) - 0.001);
    assert.equal(previous.status, 200, "the camera was read more than once before the pickup");
    const between = (Number(previous.frameT) + Number(expected.frameT)) / 2;
    assert.equal((await frameFor(page, run.run_id, between)).frameT, previous.frameT);
    await seek(between);
    const slid = Number(await page.$eval("#replay-slider", (e) => e.value));
    const answer = await frameFor(page, run.run_id, slid);
    assert.equal(answer.status, 200, `a frame at or before the slider's t ${slid}`);
    const c = await until(async () => {
      const v = await cameraShown(page);
      return v.t === String(slid) && v.state !== "" ? v : null;
    }, { timeoutMs: 15000, what: `the camera view for t ${slid}` });
    assert.equal(c.state, "frame");
    assert.ok(c.width > 0, "the image loaded");
    assert.equal(c.frameT, answer.frameT, `the frame for t ${slid}`);
    assert.equal(requests.at(-1).t, String(slid), "the last frame request asked for the slider's time");

    // Scrubbed back before the first frame: the view says there is none
    // and asks nothing; the API answers 404 there (Chromium logs the
    // probe's 404 as a console error: expected here, and only here).
    const asked = requests.length;
    await seek(0);
    const none = await until(async () => {
      const v = await cameraShown(page);
      return v.t === "0" && v.state === "none" ? v : null;
    }, { timeoutMs: 15000, what: "the camera view saying there is no frame at t 0" });
    assert.equal(none.hidden, true);
    assert.match(none.status, /no recorded frame/);
    assert.equal(requests.length, asked, "no request for a time before the first frame");
    await browser.expecting(/status of 404/, async () => {
      const first = await frameFor(page, run.run_id, extent.first_t - 0.01);
      assert.equal(first.status, 404, "no frame before the first");
    }, { count: 1 });
  });

  test("played, one frame request at a time; paused, the exact frame", async () => {
    const acquired = Number(await page.$eval(`#replay-markers .marker[data-event="cansat_acquired"]`, (m) => m.dataset.t));
    await page.click(`#replay-markers .marker[data-event="cansat_acquired"]`);
    const before = requests.length;
    mostOut = out;
    await page.selectOption("#replay-speed", "20");
    await page.click("#replay-play");
    await until(() => page.$eval("#replay-bar", (e, t) => Number(e.dataset.t) > t, acquired + 20),
      { timeoutMs: 60000, everyMs: 200, what: "the replay playing 20 s past the pickup" });
    await page.click("#replay-play");
    assert.equal(await page.$eval("#replay-bar", (e) => e.dataset.playing), "false", "paused");
    const stoppedAt = await page.$eval("#replay-bar", (e) => Number(e.dataset.t));
    assert.ok(requests.length > before, "frames were asked for while playing");
    assert.equal(mostOut, 1, "never more than one frame request out at once");
    const paused = await until(async () => {
      const s = await cameraShown(page);
      return s.state !== "" && s.t != null && Math.abs(Number(s.t) - stoppedAt) < 0.01 ? s : null;
    }, { timeoutMs: 15000, what: `the camera view at the paused time ${stoppedAt}` });
    const expected = await frameFor(page, run.run_id, paused.t);
    assert.equal(expected.status, 200, "a frame before a time past the pickup");
    assert.equal(paused.state, "frame");
    assert.equal(paused.frameT, expected.frameT, "the exact frame of where the clock stopped");
    assert.ok(paused.width > 0);

    // Hidden and shown again: the same frame comes back.
    await page.click("#camera-toggle");
    assert.equal((await cameraShown(page)).hidden, true, "hidden");
    await page.click("#camera-toggle");
    const again = await until(async () => {
      const v = await cameraShown(page);
      return v.state === "frame" && v.t === paused.t ? v : null;
    }, { timeoutMs: 15000, what: "the paused frame shown again" });
    assert.equal(again.frameT, paused.frameT);
    assert.deepEqual(browser.errors, [], "no page errors");
  });
});
