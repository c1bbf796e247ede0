// server.mjs: starts `comeback sim` for a test, reads the console link it
// prints on stdout, and stops it (by pid: SIGINT so it flushes its run log,
// SIGKILL if it lingers). Every server started is also killed when the test
// process exits, whatever happened.

import { spawn } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { fileURLToPath } from "node:url";

export const REPO = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../../..");

/** The binary under test: $COMEBACK_BIN, else $CARGO_TARGET_DIR or target/, release. */
export function binary() {
  if (process.env.COMEBACK_BIN) return path.resolve(REPO, process.env.COMEBACK_BIN);
  const target = process.env.CARGO_TARGET_DIR ? path.resolve(REPO, process.env.CARGO_TARGET_DIR) : path.join(REPO, "target");
  return path.join(target, "release", "comeback");
}

const running = new Set();
process.on("exit", () => {
  for (const child of running) {
    try {
      process.kill(child.pid, "SIGKILL");
    } catch {
      // Already gone.
    }
  }
});

/**
 * Starts a simulated mission with its console. Options: speed, args (extra
 * CLI arguments), bind (default 127.0.0.1:0), token, runsDir.
 * Resolves to {url, base, token, pid, runsDir, stderr(), stop()}.
 */
export function startServer({ speed = 40, args = [], bind = "127.0.0.1:0", token, runsDir } = {}) {
  const bin = binary();
  if (!fs.existsSync(bin)) throw new Error(`${bin} is missing: build it with cargo build --release -p backend`);
  runsDir ??= fs.mkdtempSync(path.join(os.tmpdir(), "comeback-runs-"));
  const argv = ["sim", "--bind", bind, "--speed", String(speed), "--runs-dir", runsDir, ...args];
  if (process.env.COMEBACK_WEB_DIR) argv.push("--web-dir", process.env.COMEBACK_WEB_DIR);
  const env = { ...process.env };
  if (token) env.COMEBACK_TOKEN = token;
  else delete env.COMEBACK_TOKEN;
  const child = spawn(bin, argv, { cwd: REPO, env, stdio: ["ignore", "pipe", "pipe"] });
  running.add(child);
  let stderr = "";
  let stdout = "";
  child.stderr.on("data", (d) => { stderr += d; });
  const exited = new Promise((resolve) => child.on("exit", (code, signal) => {
    running.delete(child);
    resolve({ code, signal });
  }));

  async function stop() {
    if (child.exitCode !== null || child.signalCode !== null) return exited;
    process.kill(child.pid, "SIGINT");
    const timer = setTimeout(() => {
      try {
        process.kill(child.pid, "SIGKILL");
      } catch {
        // Gone in the meantime.
      }
    }, 3000);
    const result = await exited;
    clearTimeout(timer);
    return result;
  }

  return new Promise((resolve, reject) => {
    const timeout = setTimeout(() => {
      stop();
      reject(new Error(`comeback printed no console link within 20 s; stderr:\n${stderr}`));
    }, 20000);
    child.stdout.on("data", (d) => {
      stdout += d;
      const m = stdout.match(/^console: (http:\/\/\S+)$/m);
      if (m && timeout) {
        clearTimeout(timeout);
        const url = new URL(m[1]);
        resolve({
          url: m[1],
          base: url.origin,
          token: url.searchParams.get("token"),
          port: Number(url.port),
          pid: child.pid,
          runsDir,
          stdout: () => stdout,
          stderr: () => stderr,
          stop,
        });
      }
    });
    exited.then(({ code, signal }) => {
      clearTimeout(timeout);
      reject(new Error(`comeback exited (${code ?? signal}) before printing its console link; stderr:\n${stderr}`));
    });
  });
}
