// api.js: the one way every page (console, Map Tool, calibration, the
// E-STOP) calls the ground station's HTTP API. `call` does it all: relative
// URLs (a page may be served from the binary or from --web-dir, always from
// "/"), the session cookie, the X-Comeback header and JSON body the server
// requires of a change, and the server's one error body
// {"error": {code, message, field}} (plus a 422's per-zone "zones") turned
// into an ApiError with the server's message. `get` and `post` are the two
// shorthands pages use most, both through `call`.

export class ApiError extends Error {
  /**
   * `zones`: a map save's or preview's per-zone errors
   * [{index, name, message}] (a 422 from the Map Tool's endpoints), else [].
   */
  constructor(status, code, message, field, zones) {
    super(message);
    this.status = status;
    this.code = code;
    this.field = field ?? null;
    this.zones = Array.isArray(zones) ? zones : [];
  }
}

let onUnauthorized = () => {};

/** Called with the ApiError whenever the server answers 401 (no or stale token). */
export function setUnauthorizedHandler(fn) {
  onUnauthorized = fn;
}

/** An absolute URL for an API path ("telemetry", "runs/x/log.jsonl"). */
export function apiUrl(path) {
  return new URL(`api/${path}`, document.baseURI).href;
}

/**
 * One call: `method` ("GET", "POST", "PUT", "DELETE"), an API `path`, and
 * a `body` JSON-encoded, or `text` sent as is (already JSON, e.g. an
 * imported file), or `file` (a File or Blob, sent as its bytes). `headers`
 * adds request headers (e.g. Range). `read` says what a 2xx answer is:
 * "json" (default), "text" or "blob". `timeoutMs` gives up on a call the
 * server has not answered by then (an ApiError with code "timeout"): a
 * page that must tell its user at once whether a request got through
 * (the E-STOP) cannot wait out the browser's own minutes-long limit.
 * Resolves to {status, headers, json} (or `text`, or `blob`); a non-2xx
 * answer throws an ApiError with the server's message and code.
 */
export async function call(method, path, { body, text, file, headers = {}, read = "json", timeoutMs } = {}) {
  const change = method !== "GET" && method !== "HEAD";
  const json = text ?? (body === undefined ? undefined : JSON.stringify(body));
  let res;
  try {
    res = await fetch(apiUrl(path), {
      method,
      credentials: "same-origin",
      // X-Comeback marks a change as the page's own (the server refuses
      // cookie-carried changes without it or a JSON body: cross-site forms
      // can send neither).
      headers: {
        ...(change ? { "X-Comeback": "console" } : {}),
        ...(json === undefined ? {} : { "Content-Type": "application/json" }),
        ...headers,
      },
      body: json ?? file,
      signal: timeoutMs === undefined ? undefined : AbortSignal.timeout(timeoutMs),
    });
  } catch (e) {
    if (e.name === "TimeoutError") {
      throw new ApiError(0, "timeout", `no answer from the ground station in ${timeoutMs / 1000} s`);
    }
    throw new ApiError(0, "network", `cannot reach the ground station (${e.message})`);
  }
  const answer = { status: res.status, headers: res.headers };
  if (res.ok && read === "blob") return { ...answer, blob: await res.blob() };
  const raw = await res.text();
  if (res.ok && read === "text") return { ...answer, text: raw };
  let parsed = null;
  try {
    parsed = raw ? JSON.parse(raw) : null;
  } catch {
    // Not JSON: an error's message quotes the text.
  }
  if (!res.ok) {
    const err = parsed?.error ?? {};
    const message = err.message ?? `${method} /api/${path}: HTTP ${res.status} ${raw.slice(0, 200)}`;
    const e = new ApiError(res.status, err.code ?? "http", message, err.field, parsed?.zones);
    if (res.status === 401) onUnauthorized(e);
    throw e;
  }
  return { ...answer, json: parsed };
}

/** GET `path`: its JSON. */
export const get = async (path) => (await call("GET", path)).json;

/** POST `body` (default `{}`) to `path`: the reply's JSON. `options` as `call`'s. */
export const post = async (path, body, options = {}) => (await call("POST", path, { ...options, body: body ?? {} })).json;
