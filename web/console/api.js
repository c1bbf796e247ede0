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

/**
 * One call. `body` is JSON-encoded unless `text` (already JSON, e.g. an
 * imported file) is given. Resolves to {status, json}. A non-2xx answer
 * throws `makeError(status, code, message, field, json)` (an ApiError
 * unless a page needs more of the error body).
 */
export async function call(method, path, { body, text, makeError } = {}) {
  const payload = text ?? (body === undefined ? undefined : JSON.stringify(body));
  let res;
  try {
    res = await fetch(apiUrl(path), {
      method,
      credentials: "same-origin",
      // X-Comeback marks a change as the console's own (the server refuses
      // cookie-carried changes without it or a JSON body: cross-site forms
      // can send neither).
      headers: {
        ...(method === "GET" ? {} : { "X-Comeback": "console" }),
        ...(payload === undefined ? {} : { "Content-Type": "application/json" }),
      },
      body: payload,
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
    const message = err.message ?? `${method} /api/${path}: HTTP ${res.status} ${raw.slice(0, 200)}`;
    const make = makeError ?? ((...args) => new ApiError(...args));
    const e = make(res.status, err.code ?? "http", message, err.field, json);
    if (res.status === 401) onUnauthorized(e);
    throw e;
  }
  return { status: res.status, json };
}

const request = async (method, path, body) => (await call(method, path, { body })).json;

export const get = (path) => request("GET", path);
export const post = (path, body) => request("POST", path, body ?? {});
