// The HTTP API as the page uses it: JSON and problem documents (RFC 9457), the write key kept for
// the browser session (sessionStorage), and If-Match for the data tables' ETags.

const KEY_STORAGE = 'gripdb.apiKey';

/** An answer that is not 2xx, with its problem document (or one made up in plain words when the
 *  answer was not one, e.g. a proxy's HTML page: the page never shows a raw body). */
export class ApiError extends Error {
  constructor(status, problem, response) {
    super(problem.detail || problem.title || `HTTP ${status}`);
    this.status = status;
    this.problem = problem;
    this.response = response;
  }
}

export function storedKey() {
  return sessionStorage.getItem(KEY_STORAGE);
}

export function forgetKey() {
  sessionStorage.removeItem(KEY_STORAGE);
  keyListeners.forEach((f) => f(null));
}

export function rememberKey(key) {
  sessionStorage.setItem(KEY_STORAGE, key);
  keyListeners.forEach((f) => f(key));
}

const keyListeners = [];
export function onKeyChange(listener) {
  keyListeners.push(listener);
}

// set by the page: shows the key dialog and resolves with the key, or null when cancelled
let keyPrompt = async () => null;
export function setKeyPrompt(prompt) {
  keyPrompt = prompt;
}

async function problemOf(response) {
  const type = response.headers.get('Content-Type') || '';
  if (type.includes('json')) {
    try {
      const body = await response.json();
      if (body && typeof body === 'object') {
        return { status: response.status, ...body, errors: Array.isArray(body.errors) ? body.errors : [] };
      }
    } catch (e) { /* not JSON after all: described below */ }
  }
  const words = {
    404: 'The service does not know this address.',
    413: 'The file or request is too large for the service.',
    502: 'The service is not reachable behind its proxy.',
    503: 'The service is busy or not ready; try again in a few seconds.',
    504: 'The service took too long to answer.',
  };
  return { status: response.status, title: `The service answered ${response.status}`,
           detail: words[response.status] || `The service answered with status ${response.status}.`, errors: [] };
}

/**
 * One request. options: method, json (a body sent as JSON), body (sent as is, e.g. FormData or
 * a File), headers, key (true: a write needs the key; asked for once and kept for the session;
 * 'if-given': sent when the session has one, never asked for),
 * ifMatch (an ETag), raw (true: return the Response, not its parsed JSON).
 * Throws ApiError with the problem document for any answer that is not 2xx or 304.
 */
export async function api(path, { method = 'GET', json, body, headers = {}, key = false, ifMatch, raw = false } = {}) {
  for (let attempt = 0; attempt < 3; attempt++) {
    const h = { Accept: 'application/json', ...headers };
    if (json !== undefined) h['Content-Type'] = 'application/json';
    if (ifMatch) h['If-Match'] = ifMatch;
    if (key === 'if-given') {
      // an open read that the service rate-limits per key: our own limit when we have a key,
      // else the keyless callers' shared one (service/policy.py)
      if (storedKey()) h['X-API-Key'] = storedKey();
    } else if (key) {
      let k = storedKey();
      if (!k) {
        k = await keyPrompt();
        if (!k) {
          throw new ApiError(401, { status: 401, title: 'No API key', detail: 'This needs the service\'s write key; none was given.',
                                    errors: [{ field: 'X-API-Key', problem: 'missing' }] }, null);
        }
        rememberKey(k);
      }
      h['X-API-Key'] = k;
    }
    let response;
    try {
      response = await fetch(path, { method, headers: h, body: json !== undefined ? JSON.stringify(json) : body });
    } catch (e) {
      throw new ApiError(0, { status: 0, title: 'No connection', errors: [],
                              detail: 'The service could not be reached. Is gripdb serve still running?' }, null);
    }
    if (key === true && (response.status === 401 || response.status === 403) && attempt < 2) {
      const problem = await problemOf(response);
      if ((problem.errors || []).some((e) => e.field === 'X-API-Key')) {
        forgetKey();       // a wrong or weak key: ask again
        continue;
      }
      throw new ApiError(response.status, problem, response);
    }
    if (!response.ok && response.status !== 304) {
      throw new ApiError(response.status, await problemOf(response), response);
    }
    if (raw) return response;
    if (response.status === 204) return null;
    const type = response.headers.get('Content-Type') || '';
    return type.includes('json') ? response.json() : response.text();
  }
  throw new ApiError(403, { status: 403, title: 'Key refused', detail: 'The key was refused twice.', errors: [] }, null);
}

/** A row with its ETag (for If-Match). */
export async function getWithETag(path) {
  const response = await api(path, { raw: true });
  return { row: await response.json(), etag: response.headers.get('ETag') };
}
