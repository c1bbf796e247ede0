// api.js: the calibration page's calls to the ground station. Same
// conventions as the console's api.js (relative URLs, the cookie, one error
// body turned into an ApiError with the field at fault), plus PUT and the
// reply's status (201 vs 200 when saving a profile).

import { ApiError, apiUrl, setUnauthorizedHandler } from "../console/api.js";

export { ApiError, apiUrl };

let onUnauthorized = () => {};

/** Called with the error whenever the server answers 401. */
export function onUnauthorizedError(fn) {
  onUnauthorized = fn;
  setUnauthorizedHandler(fn);
}

/** One call; `body` is JSON-encoded when given. Resolves to {status, json}. */
export async function call(method, path, body) {
  let res;
  try {
    res = await fetch(apiUrl(path), {
      method,
      credentials: "same-origin",
      headers: body === undefined ? {} : { "Content-Type": "application/json" },
      body: body === undefined ? undefined : JSON.stringify(body),
    });
  } catch (e) {
    throw new ApiError(0, "network", `cannot reach the ground station (${e.message})`);
  }
  const raw = await res.text();
  let json = null;
  try {
    json = raw ? JSON.parse(raw) : null;
  } catch {
    // Not JSON: the message below quotes the text.
  }
  if (!res.ok) {
    const err = json?.error ?? {};
    const e = new ApiError(res.status, err.code ?? "http",
      err.message ?? `${method} /api/${path}: HTTP ${res.status} ${raw.slice(0, 200)}`, err.field);
    if (res.status === 401) onUnauthorized(e);
    throw e;
  }
  return { status: res.status, json };
}

export const get = async (path) => (await call("GET", path)).json;
