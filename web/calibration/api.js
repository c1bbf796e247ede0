// api.js: the calibration page's calls to the ground station, through the
// console's one `call` (relative URLs, the cookie, one error body turned
// into an ApiError with the field at fault), with the reply's status for
// PUT (201 vs 200 when saving a profile).

import { ApiError, apiUrl, call as consoleCall, setUnauthorizedHandler } from "../console/api.js";

export { ApiError, apiUrl };

/** Called with the error whenever the server answers 401. */
export const onUnauthorizedError = setUnauthorizedHandler;

/** One call; `body` is JSON-encoded when given. Resolves to {status, json}. */
export const call = (method, path, body) => consoleCall(method, path, { body });

export const get = async (path) => (await call("GET", path)).json;
