// api.js: the Map Tool's calls to the ground station. Same conventions as
// the console's api.js (relative URLs, the cookie, one error body), plus
// what the tool needs on top: PUT and DELETE, a raw text body (imports),
// and the 422 body's per-zone errors ("zones": [{index, name, message}]),
// which the console's ApiError does not carry.

import { ApiError, apiUrl, setUnauthorizedHandler } from "../console/api.js";

export { ApiError, apiUrl, setUnauthorizedHandler };

/** An ApiError with the per-zone messages of a 422, if any. */
export class ZoneApiError extends ApiError {
  constructor(status, code, message, field, zones) {
    super(status, code, message, field);
    this.zones = zones;
  }
}

let onUnauthorized = () => {};

/** Called with the error whenever the server answers 401. */
export function onUnauthorizedError(fn) {
  onUnauthorized = fn;
  setUnauthorizedHandler(fn);
}

/**
 * One call. `body` is JSON-encoded unless `text` is given (sent as is).
 * Resolves to {status, json}; throws ApiError / ZoneApiError.
 */
export async function call(method, path, { body, text } = {}) {
  const headers = {};
  let payload;
  if (text !== undefined) {
    headers["Content-Type"] = "application/json";
    payload = text;
  } else if (body !== undefined) {
    headers["Content-Type"] = "application/json";
    payload = JSON.stringify(body);
  }
  let res;
  try {
    res = await fetch(apiUrl(path), { method, credentials: "same-origin", headers, body: payload });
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
    const e = new ZoneApiError(
      res.status,
      err.code ?? "http",
      err.message ?? `${method} /api/${path}: HTTP ${res.status} ${raw.slice(0, 200)}`,
      err.field,
      Array.isArray(json?.zones) ? json.zones : [],
    );
    if (res.status === 401) onUnauthorized(e);
    throw e;
  }
  return { status: res.status, json };
}

export const get = async (path) => (await call("GET", path)).json;
export const post = async (path, body) => (await call("POST", path, { body: body ?? {} })).json;
