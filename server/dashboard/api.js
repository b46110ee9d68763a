// The public API, with the token when the daemon wants one. Images and downloads are fetched
// (an <img src> cannot send a header) and shown through blob: URLs; event streams are read from
// fetch, since EventSource cannot send a header either.
const TOKEN_KEY = "pbgid.token";

export class ApiError extends Error {
  constructor(status, body) {
    const e = (body && body.error) || {};
    super(e.message || `HTTP ${status}`);
    this.status = status;
    this.code = e.code || "http_error";
    this.where = e.where || "";
  }
}

let onUnauthorized = () => {};

export function token() { return localStorage.getItem(TOKEN_KEY) || ""; }
export function setToken(t) { t ? localStorage.setItem(TOKEN_KEY, t) : localStorage.removeItem(TOKEN_KEY); }
export function whenUnauthorized(f) { onUnauthorized = f; }

function headers(extra) {
  const h = new Headers(extra || {});
  const t = token();
  if (t) h.set("Authorization", "Bearer " + t);
  return h;
}

async function request(path, opts = {}) {
  const res = await fetch(path, { ...opts, headers: headers(opts.headers), cache: "no-store" });
  if (res.status === 401) onUnauthorized();
  if (!res.ok) {
    let body = null;
    try { body = await res.json(); } catch (_) { /* not JSON */ }
    throw new ApiError(res.status, body);
  }
  return res;
}

/// GET/POST/... returning parsed JSON (null for 204).
export async function api(path, { method = "GET", json, body, type, signal } = {}) {
  const opts = { method, signal, headers: {} };
  if (json !== undefined) {
    opts.body = JSON.stringify(json);
    opts.headers["Content-Type"] = "application/json";
  } else if (body !== undefined) {
    opts.body = body;
    opts.headers["Content-Type"] = type;
  }
  const res = await request(path, opts);
  return res.status === 204 ? null : res.json();
}

/// A blob (image, download).
export async function blob(path, signal) {
  return (await request(path, { signal })).blob();
}

/// Is a token needed, and is the stored one right? (answers 200 either way)
export async function session(t) {
  const h = t ? { Authorization: "Bearer " + t } : {};
  const res = await fetch("/dashboard/session", { headers: h, cache: "no-store" });
  return res.json();
}

/// Reads a server-sent event stream until `signal` aborts or the stream ends; calls
/// onEvent(name, data) per event. Returns when the stream ends.
export async function events(path, onEvent, signal) {
  const res = await request(path, { signal, headers: { Accept: "text/event-stream" } });
  const reader = res.body.pipeThrough(new TextDecoderStream()).getReader();
  let buf = "";
  try {
    for (;;) {
      const { value, done } = await reader.read();
      if (done) return;
      buf += value.replace(/\r\n/g, "\n");
      let end;
      while ((end = buf.indexOf("\n\n")) >= 0) {
        const block = buf.slice(0, end);
        buf = buf.slice(end + 2);
        let name = "message";
        const data = [];
        for (const line of block.split("\n")) {
          if (line.startsWith(":")) continue;
          const colon = line.indexOf(":");
          const field = colon < 0 ? line : line.slice(0, colon);
          const val = colon < 0 ? "" : line.slice(colon + 1).replace(/^ /, "");
          if (field === "event") name = val;
          else if (field === "data") data.push(val);
        }
        if (data.length) onEvent(name, JSON.parse(data.join("\n")));
      }
    }
  } finally {
    reader.cancel().catch(() => {});
  }
}

/// Keeps an event stream open: reconnects after a drop, until `signal` aborts or onEvent
/// returns true (the last event it wanted).
export async function follow(path, onEvent, signal, onError) {
  let finished = false;
  const handle = (name, data) => { if (!finished && onEvent(name, data) === true) finished = true; };
  while (!signal.aborted && !finished) {
    try {
      await events(path, handle, signal);
      if (finished) return;
    } catch (e) {
      if (signal.aborted) return;
      if (onError) onError(e);
      if (e instanceof ApiError && e.status !== 503) return;
    }
    await new Promise((r) => setTimeout(r, 1000));
  }
}
