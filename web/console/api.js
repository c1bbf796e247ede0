// api.js: the ground station's HTTP API — fetch with relative URLs (the page
// may be served from the binary or from --web-dir, always from "/"), the
// server's one error body {"error": {code, message, field}} turned into an
// ApiError, and a hook for the page to react to 401 (no or stale token).

export class ApiError extends Error {
  constructor(status, code, message, field) {
    super(message);
    this.status = status;
    this.code = code;
    this.field = field ?? null;
  }
}

let onUnauthorized = () => {};

/** Called with the ApiError whenever the server answers 401. */
export function setUnauthorizedHandler(fn) {
  onUnauthorized = fn;
}

/** An absolute URL for an API path ("telemetry", "runs/x/log.jsonl"). */
export function apiUrl(path) {
  return new URL(`api/${path}`, document.baseURI).href;
}

async function request(method, path, body) {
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
  const text = await res.text();
  let json = null;
  try {
    json = text ? JSON.parse(text) : null;
  } catch {
    // Not JSON: keep the text for the message below.
  }
  if (!res.ok) {
    const err = json?.error ?? {};
    const e = new ApiError(
      res.status,
      err.code ?? "http",
      err.message ?? `${method} /api/${path}: HTTP ${res.status} ${text.slice(0, 200)}`,
      err.field,
    );
    if (res.status === 401) onUnauthorized(e);
    throw e;
  }
  return json;
}

export const get = (path) => request("GET", path);
export const post = (path, body) => request("POST", path, body ?? {});
