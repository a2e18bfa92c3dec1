// The station's API as the console uses it: the token (taken once from the URL's #token=, then kept in
// the tab's session storage, never in a cookie), the console's session (X-Tripod-Session), requests with
// both, and the stream of telemetry and events.

const STORE_TOKEN = 'tripod.token', STORE_SESSION = 'tripod.session';

function randomHex(n) {
  const b = new Uint8Array(n);
  crypto.getRandomValues(b);
  return Array.from(b, (x) => x.toString(16).padStart(2, '0')).join('');
}

// the token from the URL's fragment (which no request carries), moved into session storage and taken
// out of the address bar; null when there is none
export function takeToken() {
  const m = /(?:^#|&)token=([0-9a-fA-F]{16,128})/.exec(location.hash);
  if (m) {
    sessionStorage.setItem(STORE_TOKEN, m[1]);
    history.replaceState(null, '', location.pathname + location.search);
  }
  return sessionStorage.getItem(STORE_TOKEN);
}
export function setToken(t) { sessionStorage.setItem(STORE_TOKEN, t); }
export function forgetToken() { sessionStorage.removeItem(STORE_TOKEN); }

export function session() {
  let s = sessionStorage.getItem(STORE_SESSION);
  if (!s) sessionStorage.setItem(STORE_SESSION, (s = `console-${randomHex(8)}`));
  return s;
}

// a request: {status, body} (body: the answer's JSON, or {error} when there is none)
export async function call(method, path, body, opts = {}) {
  const headers = { Authorization: `Bearer ${sessionStorage.getItem(STORE_TOKEN) || ''}`, 'X-Tripod-Session': session(), 'X-Tripod-Client': 'console' };
  const init = { method, headers, cache: 'no-store', keepalive: !!opts.keepalive };
  if (body !== undefined) {
    headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  try {
    const r = await fetch(`/api/v1/${path}`, init);
    if (opts.blob) return { status: r.status, blob: r.ok ? await r.blob() : null, body: r.ok ? {} : await r.json().catch(() => ({})) };
    const j = await r.json().catch(() => ({ error: `the station answered ${r.status} without JSON` }));
    return { status: r.status, body: j };
  } catch (e) {
    return { status: 0, body: { error: `no answer from the station (${e.message})`, code: 'link' } };
  }
}

// the stream: onMessage(object, arrivalTime) for each message; reconnects every second when it closes
export function openStream(onMessage, onState) {
  let ws = null, closedByUs = false;
  function open() {
    const t = encodeURIComponent(sessionStorage.getItem(STORE_TOKEN) || '');
    ws = new WebSocket(`ws://${location.host}/api/v1/stream?token=${t}&session=${encodeURIComponent(session())}`);
    ws.onopen = () => onState(true);
    ws.onmessage = (e) => {
      const at = performance.now();
      let m;
      try { m = JSON.parse(e.data); } catch { return; }
      onMessage(m, at);
    };
    ws.onclose = () => {
      onState(false);
      if (!closedByUs) setTimeout(open, 1000);
    };
  }
  open();
  return { close() { closedByUs = true; if (ws) ws.close(); } };
}
