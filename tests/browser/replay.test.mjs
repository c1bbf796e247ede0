// replay.test.mjs: a finished run replayed in the console while another
// mission runs live, and a reload mid-mission that keeps the run so far.
// One runs folder: a headless run of the default mission first (the run to
// replay), then a live mission of the same scenario on the console. The
// reload must bring back the whole trail, plots and log (not only what came
// after it); the replay at 20x, scrubbed back to the pickup marker, must
// show on the map, panel and plots the telemetry recorded then (read back
// from the API), the live feed must not overwrite it, and "Back to live"
// must show the live run again. Steps share one server and one page.

import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import { execFile } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { binary, REPO, startServer } from "./support/server.mjs";
import { openBrowser, screenshot, telemetry, until } from "./support/browser.mjs";

const SPEED = Number(process.env.COMEBACK_TEST_SPEED ?? 20);
/** Real milliseconds to allow for `s` seconds of mission time, with room to spare. */
const mission = (s) => Math.ceil((s / SPEED) * 1000 * 1.5) + 10000;

/** Metres between two [lat, lon] (flat Earth: a few hundred metres at most). */
function metres(a, b) {
  const k = 111320;
  return Math.hypot((a[0] - b[0]) * k, (a[1] - b[1]) * k * Math.cos((a[0] * Math.PI) / 180));
}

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

const api = (page, p) => page.evaluate(async (u) => {
  const r = await fetch(`api/${u}`);
  if (!r.ok) throw new Error(`${u}: HTTP ${r.status}`);
  return r.json();
}, p);

/** What the view shows now: panel, map and plots. */
const shown = (page) => page.evaluate(() => {
  const map = document.getElementById("map").dataset;
  const plots = document.getElementById("plots").dataset;
  return {
    time: document.getElementById("mission-time").textContent,
    behavior: document.getElementById("active-behavior").dataset.behavior,
    lat: map.roverLat,
    lon: map.roverLon,
    posLat: document.getElementById("pos-rover").dataset.lat,
    trailPoints: Number(map.trailPoints || 0),
    trailFirst: (map.trailFirst || "").split(",").map(Number),
    plotPoints: Number(plots.points || 0),
    plotLastT: plots.lastT === "" || plots.lastT == null ? null : Number(plots.lastT),
    plotFirstT: window.comeback?.plots.data.t[0] ?? null,
    logTimes: [...document.querySelectorAll("#log-view .log-line")].map((l) => Number(l.textContent.trim().split(/\s+/)[0])),
    logText: document.getElementById("log-view").textContent,
  };
});

describe("console: reload keeps the run so far; a recorded run replays in the view", () => {
  let server;
  let browser;
  let page;
  let replayed;
  let start;
  const runsDir = fs.mkdtempSync(path.join(os.tmpdir(), "comeback-replay-"));

  before(async () => {
    browser = await openBrowser();
    page = browser.page;
    replayed = await headlessRun(runsDir);
    server = await startServer({ speed: SPEED, args: ["--wait-for-start"], runsDir });
  });

  after(async () => {
    if (page) await screenshot(page, "replay-final").catch(() => {});
    await browser?.close();
    await server?.stop();
    fs.rmSync(runsDir, { recursive: true, force: true });
  });

  test("a reload mid-mission brings back the whole trail, plots and log", async () => {
    await page.goto(server.url);
    await until(() => page.$eval("#conn-state", (e) => e.dataset.state === "connected"), { what: "#conn-state connected" });
    await until(async () => (await page.textContent("#mission-state")) === "ready", { what: "mission ready" });
    await page.click("#btn-start");
    // The start: the first recorded position of the live run.
    const live = await until(async () => (await api(page, "runs")).runs.find((r) => r.live && r.tick_hz != null),
      { timeoutMs: mission(60), what: "the live run in /api/runs, with its record's tick rate" });
    assert.equal(live.tick_hz, 10, "the runs list gives the record's tick rate");
    assert.equal(live.current, true);
    start = await until(async () => {
      const w = await api(page, `runs/${live.id}/telemetry?to=5`);
      const r = w.telemetry.find((s) => s.rover);
      return r ? [r.rover.lat, r.rover.lon] : null;
    }, { timeoutMs: mission(60), what: "a recorded position near the start" });
    // Far enough from the start that a trail begun at the reload would show.
    await until(async () => {
      const t = await telemetry(page);
      return t.rover && t.t > 60 && metres(start, [t.rover.lat, t.rover.lon]) > 40;
    }, { timeoutMs: mission(600), everyMs: 250, what: "the rover 40 m from the start" });
    const before = await shown(page);
    assert.ok(before.trailPoints > 3, `a trail before the reload: ${before.trailPoints} points`);
    assert.ok(metres(before.trailFirst, start) < 5, `the trail before the reload starts at the start: ${before.trailFirst}`);

    await page.reload();
    await until(() => page.$eval("#conn-state", (e) => e.dataset.state === "connected"), { what: "connected after the reload" });
    const after = await until(async () => {
      const s = await shown(page);
      return s.trailPoints > 0 && s.plotPoints > 0 && s.plotFirstT != null ? s : null;
    }, { what: "a trail and plots after the reload" });
    const history = Number(await page.$eval("#map", (e) => e.dataset.history || 0));
    assert.ok(history > 50, `recorded snapshots fed after the reload: ${history}`);
    assert.ok(metres(after.trailFirst, start) < 5,
      `the trail after the reload begins at the start (${after.trailFirst} vs ${start}), not where the reload happened`);
    assert.ok(after.trailPoints >= before.trailPoints / 2, `trail points: ${after.trailPoints} after, ${before.trailPoints} before`);
    assert.ok(after.plotFirstT <= 2, `the plots begin at the start: first t ${after.plotFirstT}`);
    assert.ok(after.plotPoints >= before.plotPoints / 2, `plot points: ${after.plotPoints} after, ${before.plotPoints} before`);
    assert.match(after.logText, /mission: run starts/, "the log view has the run's first records");
    // Live messages carry on after the history.
    const t0 = Number((await page.textContent("#mission-time")).split(" ")[0]);
    await until(async () => Number((await page.textContent("#mission-time")).split(" ")[0]) > t0 + 5,
      { timeoutMs: mission(30), what: "the panel following the live mission after the reload" });
  });

  test("a finished run replays at 20x; scrubbed back to the pickup, the view shows what was recorded then", async () => {
    /** The replayed run's snapshot at exactly mission time t. */
    const recordedAt = async (t) => {
      const [r] = (await api(page, `runs/${replayed.run_id}/telemetry?from=${t}&to=${t}`)).telemetry;
      assert.ok(r?.rover, `a recorded snapshot with a position at t ${t}`);
      return r;
    };
    const shownT = async () => Number(await page.$eval("#replay-bar", (e) => e.dataset.shownT));
    /** Pause is on exactly when the live mission runs, whatever the replay shows. */
    const controlsFollowLive = (what) => until(async () => {
      const t = await telemetry(page);
      return (await page.isEnabled("#btn-pause")) === (t.mission_state === "running");
    }, { what: `the mission buttons following the live mission (${what})` });
    const replayStart = await until(async () => {
      const r = (await api(page, `runs/${replayed.run_id}/telemetry?to=5`)).telemetry.find((x) => x.rover);
      return r ? [r.rover.lat, r.rover.lon] : null;
    }, { what: "the replayed run's first position" });
    await page.click("#runs-refresh");
    const replayButton = `[data-testid="replay-${replayed.run_id}"]`;
    await until(() => page.isEnabled(replayButton).catch(() => false), { what: "an enabled Replay button for the finished run" });
    const liveRun = (await api(page, "runs")).runs.find((r) => r.live);
    assert.equal(await page.isEnabled(`[data-testid="replay-${liveRun.id}"]`), false, "the live run is not replayed");
    await page.click(replayButton);
    await until(() => page.$eval("#replay-bar", (e) => !e.hidden && e.dataset.ready === "true"), { timeoutMs: 30000, what: "the replay loaded" });
    assert.equal(await page.$eval("body", (b) => b.classList.contains("replaying")), true);
    assert.equal(await page.textContent("#replay-run"), replayed.run_id);
    assert.match(await page.textContent("#replay-head"), /REPLAY.*not the live rover/);
    // The mission buttons still follow (and command) the live rover; E-STOP is there.
    await controlsFollowLive("at the replay's start");
    assert.equal(await page.isVisible("#controls-live"), true, "the buttons are labelled as the live rover's");
    assert.equal(await page.isEnabled("#estop"), true, "E-STOP usable during a replay");

    // Markers: every behaviour change, the pickup; none invented.
    const log = await page.evaluate(async (id) => (await (await fetch(`api/runs/${id}/log.jsonl`)).text())
      .split("\n").filter(Boolean).map((l) => JSON.parse(l)), replayed.run_id);
    const markers = await page.$$eval("#replay-markers .marker", (m) => m.map((x) => ({ kind: x.dataset.kind, event: x.dataset.event, t: Number(x.dataset.t) })));
    const changes = log.filter((r) => r.event === "behavior_changed").map((r) => r.t).sort((a, b) => a - b);
    assert.deepEqual(markers.filter((m) => m.kind === "behavior").map((m) => m.t), changes, "a marker at each behaviour change");
    const acquired = log.find((r) => r.event === "cansat_acquired");
    assert.ok(acquired, "the replayed run picked up the CanSat");
    assert.ok(markers.some((m) => m.event === "cansat_acquired" && m.t === acquired.t), "a pickup marker at cansat_acquired");
    assert.equal(markers.filter((m) => m.kind === "estop").length, 0, "no E-STOP in this run, no E-STOP marker");

    // Play at 20x until past the pickup.
    await page.selectOption("#replay-speed", "20");
    await page.click("#replay-play");
    await until(() => page.$eval("#replay-bar", (e, t) => Number(e.dataset.t) > t, acquired.t + 30),
      { timeoutMs: mission(acquired.t + 30) * 2, everyMs: 250, what: "the replay playing past the pickup" });
    await page.click("#replay-play");
    assert.equal(await page.$eval("#replay-bar", (e) => e.dataset.playing), "false", "paused");
    await until(async () => (await shown(page)).plotLastT > acquired.t + 20, { what: "plots drawn past the pickup" });
    const later = await shown(page);

    // Scrub back to the pickup marker.
    await page.click(`#replay-markers .marker[data-event="cansat_acquired"]`);
    const atPickup = await shownT();
    assert.equal(Number(await page.$eval("#replay-bar", (e) => e.dataset.t)), acquired.t, "the clock at the marker");
    assert.ok(atPickup <= acquired.t && atPickup > acquired.t - 1, `the snapshot shown (t ${atPickup}) is the last before the pickup (t ${acquired.t})`);
    const rec = await recordedAt(atPickup);
    const expectState = async (what) => {
      const s = await until(async () => {
        const v = await shown(page);
        // The plots redraw once a second: wait for them to end at the pickup.
        return v.plotLastT != null && v.plotLastT <= acquired.t && v.plotLastT > acquired.t - 1 ? v : null;
      }, { what: `plots redrawn up to the pickup (${what})` });
      assert.equal(s.time, `${rec.t.toFixed(1)} s`, `panel time (${what})`);
      assert.equal(s.behavior, String(rec.active_behavior ?? ""), `panel behaviour (${what})`);
      assert.equal(s.lat, rec.rover.lat.toFixed(7), `map rover lat (${what})`);
      assert.equal(s.lon, rec.rover.lon.toFixed(7), `map rover lon (${what})`);
      assert.equal(Number(s.posLat), rec.rover.lat, `panel position (${what})`);
      assert.ok(s.plotPoints < later.plotPoints, `fewer plot points than later on: ${s.plotPoints} < ${later.plotPoints} (${what})`);
      assert.ok(s.trailPoints < later.trailPoints, `a shorter trail than later on: ${s.trailPoints} < ${later.trailPoints} (${what})`);
      assert.ok(metres(s.trailFirst, replayStart) < 5, `the trail starts at the replayed run's start (${what})`);
      const lastLog = Math.max(...s.logTimes);
      assert.ok(lastLog <= acquired.t, `no log line from after the pickup: ${lastLog} (${what})`);
      assert.match(s.logText, /CanSat acquired/, `the pickup in the log (${what})`);
      return s;
    };
    await expectState("after the scrub");
    await screenshot(page, "replay-pickup", { fullPage: false });

    // The live mission goes on meanwhile; it must not overwrite the replay.
    const liveT = (await telemetry(page)).t;
    await until(async () => (await telemetry(page)).t > liveT + 10 || (await telemetry(page)).mission_state === "ended",
      { timeoutMs: mission(20), everyMs: 250, what: "the live mission moving on" });
    await expectState("while the live mission went on");
    await controlsFollowLive("after the scrub");

    // The slider scrubs back and forward too.
    const seek = (v) => page.$eval("#replay-slider", (e, x) => {
      e.value = String(x);
      e.dispatchEvent(new Event("input", { bubbles: true }));
    }, v);
    await seek(100);
    const at100 = await shownT();
    assert.ok(at100 <= 100 && at100 > 99, `the snapshot shown at t 100: ${at100}`);
    const rec100 = await recordedAt(at100);
    await until(async () => (await shown(page)).lat === rec100.rover.lat.toFixed(7), { what: "the map at t 100 after the slider" });
    assert.equal(await page.textContent("#mission-time"), `${rec100.t.toFixed(1)} s`);
    assert.equal(await page.$eval("#active-behavior", (e) => e.dataset.behavior), String(rec100.active_behavior ?? ""));
    await seek(acquired.t);
    await expectState("after scrubbing forward again");

    // Every export downloads.
    for (const f of ["log.jsonl", "summary.json", "run.mcap", "track.gpx", "track.kml", "telemetry.csv"]) {
      const href = await page.$eval(`[data-testid="replay-download-${f}"]`, (a) => a.href);
      const res = await page.evaluate(async (u) => {
        const r = await fetch(u);
        return { status: r.status, size: (await r.arrayBuffer()).byteLength };
      }, href);
      assert.equal(res.status, 200, `${f} downloads`);
      assert.ok(res.size > 0, `${f} is not empty`);
    }

    // Back to live: the bar goes, the view follows the live run again.
    await page.click("#replay-back");
    await until(() => page.$eval("#replay-bar", (e) => e.hidden), { what: "the replay bar hidden" });
    assert.equal(await page.$eval("body", (b) => b.classList.contains("replaying")), false);
    await until(async () => {
      const t = await telemetry(page);
      const s = await shown(page);
      return Math.abs(Number(s.time.split(" ")[0]) - t.t) < 30 && s.trailPoints > 0 && metres(s.trailFirst, start) < 5;
    }, { timeoutMs: 20000, what: "the live run in the view again, its trail from the start" });
    assert.deepEqual(browser.errors, [], "no page errors");
  });
});
