// console.test.mjs: one default long-game mission (White Lake) watched
// through the console from start to end: connection, map, rover motion,
// behaviours 1 then 3, E-STOP latch and clear, log view, plots, runs list,
// and every tick overrun named in the run log (the count itself is printed,
// not asserted: on a shared machine it measures the machine). Steps share
// one server and one page, in order.

import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import { startServer } from "./support/server.mjs";
import { openBrowser, screenshot, telemetry, until } from "./support/browser.mjs";

const SPEED = Number(process.env.COMEBACK_TEST_SPEED ?? 20);
/** Real milliseconds to allow for `s` seconds of mission time, with room to spare. */
const mission = (s) => Math.ceil((s / SPEED) * 1000 * 1.5) + 10000;

describe("mission console, default long-game mission", () => {
  let server;
  let browser;
  let page;

  before(async () => {
    // Browser first: its start-up is heavy.
    browser = await openBrowser();
    page = browser.page;
    server = await startServer({ speed: SPEED, args: ["--wait-for-start"] });
  });

  after(async () => {
    if (page) await screenshot(page, "console-final").catch(() => {});
    await browser?.close();
    await server?.stop();
  });

  test("the console link sets the cookie and the page connects", async () => {
    await page.goto(server.url);
    assert.equal(new URL(page.url()).search, "", "the token is dropped from the address bar");
    await until(() => page.$eval("#conn-state", (e) => e.dataset.state === "connected"),
      { what: "#conn-state connected" });
    assert.equal(await page.$eval("#needs-token", (e) => e.hidden), true);
    // --wait-for-start: the console's Start button sets it going.
    await until(async () => (await page.textContent("#mission-state")) === "ready", { what: "mission ready" });
    assert.equal(await page.isEnabled("#btn-start"), true);
    assert.equal(await page.isEnabled("#btn-pause"), false);
    await page.click("#btn-start");
    await until(async () => (await page.textContent("#mission-state")) === "running", { what: "mission running" });
    assert.equal(await page.isEnabled("#btn-start"), false);
    // Page-side recorder of every behaviour the panel showed, so a short phase is not missed.
    await page.evaluate(() => {
      const el = document.getElementById("active-behavior");
      window.__behaviors = [el.dataset.behavior];
      new MutationObserver(() => {
        const b = el.dataset.behavior;
        if (window.__behaviors[window.__behaviors.length - 1] !== b) window.__behaviors.push(b);
      }).observe(el, { attributes: true, attributeFilter: ["data-behavior"] });
    });
  });

  test("the active map's zones and blocked cells are drawn", async () => {
    const cells = await until(() => page.$eval("#map", (e) => Number(e.dataset.blockedCells || 0)),
      { what: "blocked cells on #map" });
    assert.ok(cells > 0, `blocked cells drawn: ${cells}`);
    // The zone layer (an SVG path) exists and the graticule and scale bar are there.
    assert.ok(await page.$$eval("#map .leaflet-overlay-pane path", (p) => p.length) > 0, "zone paths");
    assert.ok(await page.$$eval("#map .grat-label", (l) => l.length) > 2, "graticule labels");
    assert.ok(await page.$("#map .leaflet-control-scale"), "scale bar");
    assert.ok(await page.$("#rover-marker"), "rover marker");
    // Simulation truth: the CanSat toggle appears, and shows the true CanSat.
    await page.waitForSelector("#toggle-truth", { state: "visible" });
    assert.equal(await page.$("#cansat-truth"), null, "truth hidden by default");
    await page.check("#toggle-truth");
    await page.waitForSelector("#cansat-truth", { state: "attached" });
  });

  test("the rover marker moves", async () => {
    const pos = () => page.$eval("#map", (e) => [Number(e.dataset.roverLat), Number(e.dataset.roverLon)]);
    const start = await until(async () => {
      const p = await pos();
      return Number.isFinite(p[0]) && p[0] !== 0 ? p : null;
    }, { what: "a rover position on #map" });
    await until(async () => {
      const [lat, lon] = await pos();
      // About 5 m.
      return Math.hypot(lat - start[0], (lon - start[1]) * Math.cos((lat * Math.PI) / 180)) > 4.5e-5;
    }, { timeoutMs: mission(900), what: "the rover marker to move 5 m" });
  });

  test("E-STOP stops the rover; clearing it leaves it paused until Resume", async () => {
    // Wait until it really drives out (behaviour 1, commanded forward).
    await until(async () => {
      const t = await telemetry(page);
      return t.active_behavior === 1 && t.rover?.speed_mps > 0.5;
    }, { timeoutMs: mission(900), everyMs: 250, what: "the rover driving out in behaviour 1" });
    await page.click("#estop");
    const stopped = await until(async () => {
      const t = await telemetry(page);
      return t.estop && Math.abs(t.rover?.speed_mps ?? 1) < 0.05 && t.actuator.speed === 0 ? t : null;
    }, { timeoutMs: 10000, everyMs: 250, what: "estop true and speed ~0" });
    assert.equal(stopped.estop, true);
    await until(() => page.$eval("#estop-state", (e) => e.dataset.latched === "true"), { what: "panel shows E-STOP latched" });
    assert.equal(await page.isEnabled("#btn-estop-clear"), true);
    await screenshot(page, "console-estop", { fullPage: false });
    // Latched: still stopped a moment later.
    await new Promise((r) => setTimeout(r, 1000));
    const still = await telemetry(page);
    assert.equal(still.estop, true);
    assert.ok(Math.abs(still.rover.speed_mps) < 0.05, `still stopped: ${still.rover.speed_mps}`);

    // Resume does not apply while latched: the button is off.
    assert.equal(await page.isEnabled("#btn-resume"), false);

    await page.click("#btn-estop-clear");
    const cleared = await until(async () => {
      const t = await telemetry(page);
      return !t.estop ? t : null;
    }, { timeoutMs: 10000, everyMs: 250, what: "estop cleared" });
    assert.equal(cleared.mission_state, "paused", "clearing leaves the mission paused");
    await until(() => page.$eval("#estop-state", (e) => e.dataset.latched === "false" && e.textContent === "E-STOP cleared — Resume to drive"),
      { what: "panel says E-STOP cleared — Resume to drive" });
    // Cleared but not resumed: still stopped a moment later.
    await new Promise((r) => setTimeout(r, 1000));
    const waiting = await telemetry(page);
    assert.equal(waiting.mission_state, "paused");
    assert.ok(Math.abs(waiting.rover.speed_mps) < 0.05, `still stopped after clear: ${waiting.rover.speed_mps}`);

    await until(() => page.isEnabled("#btn-resume"), { what: "Resume enabled once cleared" });
    await page.click("#btn-resume");
    await until(async () => {
      const t = await telemetry(page);
      return !t.estop && t.mission_state !== "paused" && t.rover?.speed_mps > 0.3;
    }, { timeoutMs: 10000, everyMs: 250, what: "the rover moving again after Resume" });
    await until(() => page.$eval("#estop-state", (e) => e.textContent === "E-STOP clear"), { what: "panel shows E-STOP clear" });

    // Every text the E-STOP note shows, however briefly, so a check does not
    // depend on when it polls.
    await page.evaluate(() => {
      window.__estopNotes = [];
      const note = document.getElementById("estop-note");
      new MutationObserver(() => window.__estopNotes.push(note.textContent))
        .observe(note, { childList: true, characterData: true, subtree: true });
    });
    const noteSaid = (prefix, what) => until(
      () => page.evaluate((p) => window.__estopNotes.some((t) => t.startsWith(p)), prefix),
      { what: async () => what }).catch(async (e) => {
      const seen = await page.evaluate(() => window.__estopNotes);
      throw new Error(`${e.message}; the note said ${JSON.stringify(seen)}`);
    });
    const clearAndResume = async (what) => {
      await page.evaluate(async () => {
        const post = (p) => fetch(p, { method: "POST", headers: { "Content-Type": "application/json" }, body: "{}" });
        await post("api/estop/clear");
        await post("api/mission/resume");
      });
      await until(async () => {
        const t = await telemetry(page);
        return !t.estop && t.mission_state !== "paused";
      }, { timeoutMs: 10000, everyMs: 250, what });
    };

    // With its POST refused (a crowd of connections at the server, say),
    // the E-STOP still gets through over the open WebSocket, and the note
    // says the live link carried it.
    await page.route("**/api/estop", (r) => r.abort());
    await browser.expecting(/ERR_FAILED/, async () => {
      await page.keyboard.press("Escape");
      await until(async () => (await telemetry(page)).estop, { timeoutMs: 10000, everyMs: 250, what: "estop latched over the WebSocket alone" });
      await noteSaid("E-STOP sent over the live link", "the note to say the live link carried it");
      // The refused POST's console error is set aside while this runs.
      await page.unroute("**/api/estop");
      await clearAndResume("cleared and resumed after the WebSocket E-STOP");
    });

    // With its POST never answered (a server too busy to reply), the same:
    // the note names the live link without waiting on HTTP.
    await page.evaluate(() => { window.__estopNotes.length = 0; });
    await page.route("**/api/estop", () => {});
    await page.keyboard.press("Escape");
    await until(async () => (await telemetry(page)).estop, { timeoutMs: 10000, everyMs: 250, what: "estop latched while the POST hangs" });
    await noteSaid("E-STOP sent over the live link; HTTP pending", "the note to name the live link before HTTP answers");
    await page.unroute("**/api/estop");
    await clearAndResume("cleared and resumed after the unanswered POST");
  });

  test("the log view shows subscribed records and pauses", async () => {
    await page.selectOption("#log-level", "debug");
    await page.check('[data-testid="logc-controller"]');
    await until(() => page.$$eval('#log-view .log-line[data-component="controller"]:not([hidden])', (l) => l.length > 0),
      { what: "controller lines in #log-view" });
    const others = await page.$$eval("#log-view .log-line:not([hidden])", (l) => l.filter((x) => x.dataset.component !== "controller").length);
    assert.equal(others, 0, "only the ticked component is shown");
    await page.click("#log-pause");
    const n = await page.$$eval("#log-view .log-line", (l) => l.length);
    await new Promise((r) => setTimeout(r, 1000));
    assert.equal(await page.$$eval("#log-view .log-line", (l) => l.length), n, "paused: no new lines");
    assert.match(await page.textContent("#log-info"), /paused, \d+ new line/);
    await page.click("#log-pause");
    // Back to the default so the rest of the run is not flooded with debug lines.
    await page.uncheck('[data-testid="logc-controller"]');
    await page.selectOption("#log-level", "info");
  });

  test("the active behaviour goes 1 then 3 and the mission completes", async () => {
    await until(async () => (await page.$eval("#active-behavior", (e) => e.dataset.behavior)) === "3",
      { timeoutMs: mission(1500), everyMs: 250, what: "behaviour 3 (long game home)" });
    // The flag is shown once the home route is known.
    assert.ok(await page.$('[data-testid="flag"]'), "flag marker");
    await until(async () => (await page.$eval("#mission-state", (e) => e.dataset.state)) === "ended",
      { timeoutMs: mission(1500), everyMs: 250, what: "mission ended" });
    assert.equal(await page.textContent("#mission-state"), "ended: success (completed)");
    const seen = await page.evaluate(() => window.__behaviors.filter((b) => b !== ""));
    const i1 = seen.indexOf("1");
    const i3 = seen.indexOf("3");
    assert.ok(i1 >= 0 && i3 > i1, `behaviours seen in order 1 then 3: ${seen.join(",")}`);
  });

  test("every tick overrun is named in the run log, plots filled, runs list links to the log", async (ctx) => {
    const t = await telemetry(page);
    await screenshot(page, "console-completed");
    // The run has ended: its summary and log are complete. Every tick that
    // overran the sped-up period is named in the log.
    const run = await until(() => page.evaluate(async () => {
      const r = (await (await fetch("api/runs")).json()).runs[0];
      return r.summary ? r : null;
    }), { what: "the completed run's summary" });
    const overruns = await page.evaluate(async (id) => {
      const text = await (await fetch(`api/runs/${id}/log.jsonl`)).text();
      return text.split("\n").filter((l) => l.includes("tick overran"))
        .map((l) => JSON.parse(l)).map((r) => ({ t: r.t, took: r.took_ms }));
    }, run.id);
    const said = overruns.map((o) => `t=${o.t} took ${o.took.toFixed(1)} ms`).join("; ");
    assert.equal(overruns.length, run.summary.tick_overruns, `the log names every overrun: ${said}`);
    // How many there were is the machine's load as much as ours: a figure
    // to read (bench_fanout measures it), not a bound to assert.
    ctx.diagnostic(`tick overruns at ${SPEED}x: ${run.summary.tick_overruns} of ${run.summary.ticks} ticks${said ? ` (${said})` : ""}`);
    assert.equal(await page.textContent("#tick-overruns"), String(t.tick_overruns));
    const points = await page.$eval("#plots", (e) => Number(e.dataset.points || 0));
    assert.ok(points > 50, `plot points: ${points}`);
    assert.equal(await page.$$eval("#plots .uplot", (p) => p.length), 3);
    await page.click("#runs-refresh");
    const href = await until(() => page.$eval("#runs tbody", (b) => b.querySelector("a")?.href ?? null), { what: "a run log link" });
    const res = await page.evaluate(async (u) => {
      const r = await fetch(u);
      const text = await r.text();
      return { status: r.status, first: text.split("\n")[0] };
    }, href);
    assert.equal(res.status, 200);
    assert.equal(JSON.parse(res.first).event, "run_started");
    assert.deepEqual(browser.errors, [], "no page errors");
  });
});
