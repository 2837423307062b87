// SPDX-License-Identifier: AGPL-3.0-or-later
// The control API from the page: the token lives in this tab's
// sessionStorage only and goes out as the bearer header (no cookie, so no
// foreign page can ride on it). Every error is the API's own words.

const KEY = 'wood3d.token';

export function token() { return sessionStorage.getItem(KEY); }
export function setToken(t) { sessionStorage.setItem(KEY, t); }
export function forget() { sessionStorage.removeItem(KEY); }

// A link "…/#token=T" (wood3d ctl console-url) logs in and is cleaned from
// the address bar at once; the fragment never reaches a server.
export function tokenFromLink() {
  const m = /(?:^#|&)token=([^&]+)/.exec(location.hash);
  if (!m) return;
  setToken(decodeURIComponent(m[1]));
  history.replaceState(null, '', location.pathname + location.search);
}

export class ApiError extends Error {
  constructor(status, message) { super(message); this.status = status; }
}

async function call(method, path, body, tok = token()) {
  let res;
  try {
    res = await fetch(path, {
      method,
      headers: { Authorization: `Bearer ${tok || ''}`, ...(body ? { 'Content-Type': 'application/json' } : {}) },
      body: body ? JSON.stringify(body) : undefined,
      credentials: 'omit',
      cache: 'no-store',
    });
  } catch (e) {
    throw new ApiError(0, `the daemon does not answer (${e.message})`);
  }
  return res;
}

async function explain(res) {
  let text = `${res.status} ${res.statusText}`;
  try {
    const j = await res.json();
    if (j && typeof j.error === 'string') text = j.error;
  } catch { /* not JSON: the status line says it */ }
  return new ApiError(res.status, text);
}

export async function getJson(path, tok) {
  const res = await call('GET', path, undefined, tok);
  if (!res.ok) throw await explain(res);
  return res.json();
}

export async function post(path, body) {
  const res = await call('POST', path, body);
  if (!res.ok) throw await explain(res);
  return res.json();
}

// A session's file as an object URL (an <img> cannot send the header).
export async function fileUrl(session, rel) {
  const res = await call('GET', `/v1/sessions/${encodeURIComponent(session)}/files/${rel}`);
  if (!res.ok) throw await explain(res);
  return URL.createObjectURL(await res.blob());
}

export async function fileJson(session, rel) {
  const res = await call('GET', `/v1/sessions/${encodeURIComponent(session)}/files/${rel}`);
  if (!res.ok) throw await explain(res);
  return res.json();
}
