// The jog's dead man's handle, on a thread of its own: the page's drawing keeps its main thread busy,
// and confirmations from there come late (measured: 40 to 150 ms apart on a software renderer, past
// the station's 100 ms). This worker starts the jog, confirms it every 30 ms while the page says the
// button is held, and ends it when told, or when the page has said nothing for 250 ms (a page that
// hangs lets its jog go). A closed tab ends the worker, and the lease lapses within 120 ms.
let jog = null, timer = 0, lastPing = 0, auth = null;

async function post(path, body) {
  const r = await fetch(`/api/v1/${path}`, {
    method: 'POST', cache: 'no-store', keepalive: path === 'jog/end',
    headers: { Authorization: `Bearer ${auth.token}`, 'X-Tripod-Session': auth.session, 'X-Tripod-Client': 'console', 'Content-Type': 'application/json' },
    body: JSON.stringify(body),
  });
  return { status: r.status, body: await r.json().catch(() => ({})) };
}
function stop(why) {
  clearInterval(timer);
  timer = 0;
  const j = jog;
  jog = null;
  if (j !== null && j !== 'starting') post('jog/end', { jog: j }).catch(() => {});
  postMessage({ type: 'ended', why });
}
onmessage = async (e) => {
  const m = e.data;
  lastPing = performance.now();
  if (m.type === 'start') {
    auth = { token: m.token, session: m.session };
    jog = 'starting';
    const r = await post('jog', m.body).catch((x) => ({ status: 0, body: { error: String(x) } }));
    if (jog !== 'starting') {  // (let go before the station answered)
      if (r.status === 200) post('jog/end', { jog: r.body.jog }).catch(() => {});
      return;
    }
    if (r.status !== 200) {
      jog = null;
      postMessage({ type: 'refused', answer: r });
      return;
    }
    jog = r.body.jog;
    postMessage({ type: 'started', jog });
    timer = setInterval(async () => {
      if (jog === null) return;
      if (performance.now() - lastPing > 250) return stop('the page stopped saying the button is held');
      const a = await post('jog/alive', { jog }).catch(() => ({ status: 0 }));
      if (a.status !== 200 && jog !== null) stop(`the station answered ${a.status}`);
    }, 30);
  } else if (m.type === 'end') {
    if (jog === 'starting') jog = null;
    else if (jog !== null) stop('let go');
  }
};
