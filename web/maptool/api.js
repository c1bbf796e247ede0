// api.js: the Map Tool's calls to the ground station. Same conventions as
// the console's api.js (relative URLs, the cookie, one error body), plus
// what the tool needs on top: PUT and DELETE, a raw text body (imports),
// and the 422 body's per-zone errors ("zones": [{index, name, message}]),
// which the console's ApiError does not carry.

import { ApiError, apiUrl, call as consoleCall, setUnauthorizedHandler } from "../console/api.js";

export { ApiError, apiUrl, setUnauthorizedHandler };

/** An ApiError with the per-zone messages of a 422, if any. */
export class ZoneApiError extends ApiError {
  constructor(status, code, message, field, zones) {
    super(status, code, message, field);
    this.zones = zones;
  }
}

/** Called with the error whenever the server answers 401. */
export const onUnauthorizedError = setUnauthorizedHandler;

const zoneError = (status, code, message, field, json) =>
  new ZoneApiError(status, code, message, field, Array.isArray(json?.zones) ? json.zones : []);

/**
 * One call. `body` is JSON-encoded unless `text` is given (sent as is).
 * Resolves to {status, json}; throws ApiError / ZoneApiError.
 */
export const call = (method, path, { body, text } = {}) =>
  consoleCall(method, path, { body, text, makeError: zoneError });

export const get = async (path) => (await call("GET", path)).json;
export const post = async (path, body) => (await call("POST", path, { body: body ?? {} })).json;
