// mapfile.test.mjs: the console's own UTM formulas and blocked-cell decoding
// (plain node, no browser): reference values from docs/design.md, the bit order
// example from maps/README.md, and White Lake's cells lining up with its
// no-go line.

import { test } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import path from "node:path";
import { REPO } from "./support/server.mjs";
import { toLatLon, toUtm } from "../../web/shared/utm.js";
import { blockedRuns, decodeBlocked } from "../../web/shared/mapfile.js";

test("UTM forward and inverse match the reference point", () => {
  const { easting, northing } = toUtm(39.6, -119.9, 11, "S");
  assert.ok(Math.abs(easting - 250998.402) < 0.01, `easting ${easting}`);
  assert.ok(Math.abs(northing - 4387381.318) < 0.01, `northing ${northing}`);
  const [lat, lon] = toLatLon(250998.402, 4387381.318, 11, "S");
  assert.ok(Math.abs(lat - 39.6) < 1e-7 && Math.abs(lon + 119.9) < 1e-7, `${lat}, ${lon}`);
  // Southern hemisphere and the far edge of a zone round-trip too.
  for (const [la, lo, zone, letter] of [[-33.9, 18.4, 34, "H"], [45.0, -120.9, 10, "T"], [0.5, 3.1, 31, "N"]]) {
    const u = toUtm(la, lo, zone, letter);
    const [la2, lo2] = toLatLon(u.easting, u.northing, zone, letter);
    assert.ok(Math.abs(la2 - la) < 1e-8 && Math.abs(lo2 - lo) < 1e-8, `${la},${lo} -> ${la2},${lo2}`);
  }
});

test("blocked bits are row-major from the south-west, LSB first", () => {
  // maps/README.md: in a 5x3 grid, cell (3, 1) is bit 8, bit 0 of byte 1.
  const b64 = Buffer.from([0x00, 0x01]).toString("base64");
  const blocked = decodeBlocked(b64, 5, 3);
  assert.deepEqual([...blocked.keys()].filter((i) => blocked[i]), [8]);
  assert.deepEqual(blockedRuns(blocked, 5, 3), [{ y: 1, x0: 3, x1: 4 }]);
});

test("White Lake's blocked cells cover its no-go line", () => {
  const m = JSON.parse(fs.readFileSync(path.join(REPO, "maps/white_lake.json"), "utf8"));
  const blocked = decodeBlocked(m.blocked, m.width, m.height);
  const cellOf = (lat, lon) => {
    const u = toUtm(lat, lon, m.utm_zone, m.utm_letter);
    const x = Math.floor((u.easting - m.origin.easting) / m.cell_m);
    const y = Math.floor((u.northing - m.origin.northing) / m.cell_m);
    return y * m.width + x;
  };
  const line = m.zones.features.find((f) => f.geometry.type === "LineString");
  assert.ok(line, "white_lake has a line zone");
  const [[lon0, lat0], [lon1, lat1]] = line.geometry.coordinates;
  for (let k = 0; k <= 50; k += 1) {
    const f = k / 50;
    assert.equal(blocked[cellOf(lat0 + f * (lat1 - lat0), lon0 + f * (lon1 - lon0))], 1, `line point ${k} in a blocked cell`);
  }
  // And nothing far from the line is blocked.
  const count = blocked.reduce((a, b) => a + b, 0);
  assert.ok(count > 0 && count < 40, `blocked cells: ${count}`);
});
