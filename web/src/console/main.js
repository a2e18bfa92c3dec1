// tripod's console: the live machine, targets by click, a preview before every move, the commands, the
// jog pad, the taught points, the status and the session's log. Everything shown comes from the
// station (GET status four times a second, the stream's telemetry and events) and is written as text:
// nothing from the machine or a robot file is inserted as HTML.
import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';
import './console.css';
import { call, forgetToken, openStream, session, setToken, takeToken } from './api.js';
import { createLive3d } from './live3d.js';
import { createSection } from './sections.js';
import { FORCE_LEGEND } from '../machine3d.js';

const $ = (id) => document.getElementById(id);
function el(tag, attrs = {}, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}
const f3 = (v, d = 3) => (v === null || v === undefined || !Number.isFinite(v) ? '—' : v.toFixed(d));
const mm = (v) => (v === null || v === undefined ? '—' : `${(v * 1e3).toFixed(1)} mm`);

const C = {
  status: null, preview: null, previewAt: null, robot: null, live: null, section: null, latest: null,
  jog: null, streamOpen: false, log: [], answers: [], ready: false, errors: [],
};
window.tripodConsole = C;
window.addEventListener('error', (e) => C.errors.push(String(e.message)));

// --- the answer line: what the station said to the last command -------------------------------------------
function say(what, r) {
  const a = $('answer');
  const ok = r.status >= 200 && r.status < 300;
  a.className = ok ? '' : 'refused';
  a.textContent = ok ? `${what}: ${r.body.result || 'ok'}${r.body.note ? ` (${r.body.note})` : ''}` : `${what} refused: ${r.body.error || r.status}`;
  C.answers.push({ what, status: r.status, body: r.body, t: performance.now() });
}

// --- commands ---------------------------------------------------------------------------------------
async function command(verb) {
  const r = await call('POST', verb, {});
  say(verb === 'estop' ? 'E-stop' : verb, r);
  refresh();
  return r;
}
function wireCommands() {
  $('hold').addEventListener('click', () => command('hold'));
  $('resume').addEventListener('click', () => command('resume'));
  $('stop').addEventListener('click', () => command('stop'));
  $('clear').addEventListener('click', () => command('clear'));
  $('estop').addEventListener('click', () => {
    // the DCU's tick at the click: the latest sample's, carried on by the time since the station had it
    const L = C.latest, wall = (performance.timeOrigin + performance.now()) / 1000, speed = (C.status && C.status.link && C.status.link.speed) || 1;
    C.estopClick = { t: performance.now(), tick: L && L.sent ? L.tick + Math.max(0, wall - L.sent) * 1000 * speed : null };
    command('estop');
  });
  $('go').addEventListener('click', async () => {
    if (!C.preview) return;
    const r = await call('POST', 'go', { preview: C.preview.preview });
    say('Go', r);
    if (r.status === 200) {
      C.live.clearTrail();
      C.preview = { ...C.preview, ran: true };
    }
    refresh();
  });
  $('take-control').addEventListener('click', async () => {
    const mine = C.status && C.status.control && C.status.control.yours;
    const r = await call('POST', 'control', mine ? { release: true } : { take: true });
    say(mine ? 'release control' : 'take control', r);
    refresh();
  });
  const typing = (e) => e.target && ((e.target.tagName === 'INPUT' && e.target.type !== 'range' && e.target.type !== 'radio' && e.target.type !== 'checkbox') || e.target.tagName === 'SELECT');
  document.addEventListener('keydown', (e) => {
    if (e.key === 'Escape') {
      e.preventDefault();
      $('estop').click();
    } else if (e.code === 'Space' && !typing(e)) {
      e.preventDefault();  // (and so the focused button is not pressed as well: Space on a focused Go holds)
      command('hold');
    }
  });
}

// --- the target and its preview -------------------------------------------------------------------------
function targetXYZ() { return [Number($('tx').value), Number($('ty').value), Number($('tz').value)]; }
function setTargetXYZ(p) {
  $('tx').value = p[0].toFixed(3), $('ty').value = p[1].toFixed(3), $('tz').value = p[2].toFixed(3);
  const inside = C.section.inside(p);
  C.section.setTarget(p, inside);
  C.live.setTarget(p);
  hint();
}
// what the section says of the target (once its curves are in)
function hint() {
  const p = C.section.state.target;
  if (!p) return;
  const at = `target (${p.map((v) => v.toFixed(3)).join(', ')}) m`;
  const onPlane = Math.abs(p[C.section.state.axis === 'z' ? 2 : 0] - C.section.state.value) < 0.005;
  $('section-hint').textContent = !onPlane ? `${at}: not on this section's plane.`
    : C.section.state.loading ? `${at}.`
    : C.section.state.targetInside ? `${at}: inside the service area. Preview it.`
    : `${at}: outside the service area. Preview offers the nearest point.`;
}
async function preview(body) {
  // (while a preview is planned, none is there to run)
  C.preview = null;
  updateGo();
  $('unreachable').hidden = true;
  C.section.setNearest(null);
  const r = await call('POST', 'move', body);
  if (r.status === 422 && r.body.code === 'unreachable') {
    C.preview = null;
    C.unreachable = r.body;
    const n = r.body.nearest;
    $('unreachable-text').textContent = n
      ? `Outside the service area: ${r.body.error}. The nearest reachable point is (${n.map((v) => v.toFixed(3)).join(', ')}) m.`
      : `Outside the service area: ${r.body.error}.`;
    $('use-nearest').hidden = !n;
    $('unreachable').hidden = false;
    if (n) C.section.setNearest(n);
    showPreview(null, r.body.error);
    say('preview', r);
    return r;
  }
  if (r.status !== 200) {
    C.preview = null;
    showPreview(null, r.body.error);
    say('preview', r);
    return r;
  }
  C.preview = r.body;
  C.previewAt = { moves: C.status ? C.status.moves_completed : null };
  C.live.setPlanned(r.body.path);
  showPreview(r.body);
  $('answer').className = '';
  $('answer').textContent = `preview ${r.body.preview}: ${r.body.feasible ? 'feasible' : 'not feasible'}`;
  updateGo();
  return r;
}
function showPreview(p, why) {
  const box = $('preview-body');
  box.replaceChildren();
  if (!p) {
    box.append(el('div', { class: 'infeasible' }, why || 'no preview'));
    C.live.setPlanned([]);
    updateGo();
    return;
  }
  const dl = el('dl');
  const row = (k, v, cls) => { dl.append(el('dt', {}, k), el('dd', cls ? { class: cls } : {}, v)); };
  row('verdict', p.feasible ? 'feasible: certified at every instant' : 'not feasible', p.feasible ? 'feasible' : 'infeasible');
  if (!p.feasible) row('reasons', (p.reasons || []).join('; ') || '—');
  row('preview', `${p.preview}${p.retarget ? ` (re-targets move ${p.retarget})` : ''}`);
  row('law', p.law);
  row('T', p.T === null ? '—' : `${p.T.toFixed(3)} s${p.least_T ? ` (least ${p.least_T.toFixed(3)} s)` : ''}`);
  const e = p.end.pose;
  row('end pose', `(${f3(e.x)}, ${f3(e.y)}, ${f3(e.z)}) m`);
  row('end tilt', `${f3(p.end.tilt, 4)} rad`);
  if (p.nearest_taken) row('note', 'the nearest reachable point was taken');
  const lim = p.speed_limit ? p.speed_limit.unloaded : null;
  row('peak speed', `${(p.peak_speed || []).map((v) => `${(v * 1e3).toFixed(0)}`).join(', ')} mm/s (limit ${lim ? (lim * 1e3).toFixed(0) : '—'} mm/s unloaded)`);
  row('peak force', `${(p.peak_force || []).map((v) => v.toFixed(0)).join(', ')} N (limit ${p.force_limit} N)`);
  row('certificate', p.certificate);
  box.append(dl);
  updateGo();
}
function previewCurrent() {
  const p = C.preview, s = C.status;
  if (!p || !p.feasible || p.ran || !s || !s.link || !s.link.ready) return false;
  if (p.retarget) return !!(s.move && s.move.move === p.retarget);
  if (s.move || s.jog || s.program || s.state.word !== 'ready') return false;
  if (C.previewAt && C.previewAt.moves !== null && s.moves_completed !== C.previewAt.moves) return false;
  const l = C.latest ? C.latest.measured : s.lengths;
  return !!l && p.start.lengths.every((v, i) => Math.abs(v - l[i]) <= 0.001);
}
function updateGo() { $('go').disabled = !previewCurrent(); }

// a move's fields from the panel: the law, T (auto or seconds), the payload
function moveBody(to) {
  const b = { to, law: $('law').value, payload: Number($('payload').value) || 0 };
  const T = $('duration').value.trim();
  if (T && T !== 'auto' && b.law !== 'fastest') b.T = Number(T);
  return b;
}
function wireTarget() {
  $('preview').addEventListener('click', () => preview(moveBody(targetXYZ())));
  $('use-nearest').addEventListener('click', () => {
    const n = C.unreachable && C.unreachable.nearest;
    if (!n) return;
    setTargetXYZ(n);
    preview(moveBody(n));
  });
  for (const id of ['tx', 'ty', 'tz']) {
    $(id).addEventListener('change', () => {
      const p = targetXYZ(), i = C.section.state.axis === 'z' ? 2 : 0;
      if (Math.abs(p[i] - Number($('plane-value').value)) > 0.004) {  // (the section follows the typed plane)
        $('plane-value').value = String(p[i]);
        loadSection();
      }
      setTargetXYZ(p);
    });
  }
  const planeInputs = document.querySelectorAll('input[name=plane]');
  planeInputs.forEach((r) => r.addEventListener('change', () => setPlane(r.value)));
  $('plane-value').addEventListener('input', () => loadSection());
}
let sectionTimer = 0;
function setPlane(axis) {
  const b = C.robot.robot.derived.service_area_bounds, i = axis === 'z' ? 2 : 0;
  const s = $('plane-value');
  s.min = String(Math.ceil(b.min[i] * 100) / 100), s.max = String(Math.floor(b.max[i] * 100) / 100);
  s.value = String(Math.min(Number(s.max), Math.max(Number(s.min), targetXYZ()[i])));
  $('plane-label').textContent = axis;
  C.section.state.axis = axis;
  loadSection();
}
function loadSection() {
  const axis = C.section.state.axis, v = Number($('plane-value').value);
  $('plane-out').textContent = `${v.toFixed(2)} m`;
  C.section.setLoading();
  clearTimeout(sectionTimer);
  sectionTimer = setTimeout(async () => {
    for (let k = 0; k < 40; ++k) {
      const r = await call('GET', `section?axis=${axis}&value=${v.toFixed(2)}`);
      if (r.status === 200) {
        if (axis === C.section.state.axis && Math.abs(Number($('plane-value').value) - v) < 1e-9) {
          C.section.setSection(axis, r.body.value, r.body.curves);
          hint();
        }
        return;
      }
      if (r.status !== 503) return;
      await new Promise((res) => setTimeout(res, 250));
    }
  }, 60);
}

// --- the jog pad: a jog runs while its button is held down ---------------------------------------------
const JOGS = [
  ...[1, 2, 3, 4].flatMap((n) => [[`rod ${n} −`, { rod: n }, -1], [`rod ${n} +`, { rod: n }, 1]]),
  ...['x', 'y', 'z'].flatMap((a) => [[`${a} −`, { axis: a }, -1], [`${a} +`, { axis: a }, 1]]),
  ['tilt −', { tilt: true }, -1], ['tilt +', { tilt: true }, 1], ['turntable −', { turntable: true }, -1], ['turntable +', { turntable: true }, 1],
];
function jogBody(spec, sign) {
  const f = Number($('jog-speed').value);
  if (spec.rod) return { rod: spec.rod, speed: sign * f };
  if (spec.axis) return { axis: spec.axis, speed: sign * f * 0.1 };
  if (spec.tilt) return { tilt: true, speed: sign * f * 0.2 };
  return { turntable: true, speed: sign * f * 0.05 };
}
// the confirmations come from a worker (jog_worker.js): the page tells it the button is still held
// every 50 ms, and when it is let go
let jogWorker = null;
function startJog(button, spec, sign) {
  if (C.jog) endJog();
  if (!jogWorker) {
    jogWorker = new Worker('jog-worker.js');
    jogWorker.onmessage = (e) => {
      const m = e.data, j = C.jog;
      if (m.type === 'refused') {
        if (j) say(`jog ${j.button.textContent}`, m.answer);
        if (j) j.button.classList.remove('active');
        C.jog = null;
      } else if (m.type === 'started' && j) {
        j.id = m.jog;
      } else if (m.type === 'ended' && j) {
        j.button.classList.remove('active');
        clearInterval(j.ping);
        C.jog = null;
      }
    };
  }
  const j = { button, id: null, ping: 0 };
  C.jog = j;
  button.classList.add('active');
  jogWorker.postMessage({ type: 'start', body: jogBody(spec, sign), token: sessionStorage.getItem('tripod.token'), session: session() });
  j.ping = setInterval(() => jogWorker.postMessage({ type: 'held' }), 50);
}
function endJog() {
  const j = C.jog;
  if (!j) return;
  C.jog = null;
  clearInterval(j.ping);
  j.button.classList.remove('active');
  if (jogWorker) jogWorker.postMessage({ type: 'end' });
}
function wireJog() {
  const pad = $('jog-pad');
  for (const [label, spec, sign] of JOGS) {
    const b = el('button', { type: 'button', 'aria-label': label }, label);
    b.addEventListener('pointerdown', (e) => { e.preventDefault(); startJog(b, spec, sign); });
    for (const ev of ['pointerup', 'pointercancel', 'pointerleave']) b.addEventListener(ev, () => { if (C.jog && C.jog.button === b) endJog(); });
    b.addEventListener('contextmenu', (e) => e.preventDefault());
    pad.append(b);
  }
  $('jog-speed').addEventListener('input', () => ($('jog-speed-out').textContent = `${Math.round(Number($('jog-speed').value) * 100)} %`));
  // a hidden page, a lost focus, a closed tab: the jog stops
  document.addEventListener('visibilitychange', () => { if (document.hidden) endJog(); });
  window.addEventListener('blur', endJog);
  window.addEventListener('pagehide', endJog);
}

// --- taught points and programs -----------------------------------------------------------------------
async function loadPoints() {
  const r = await call('GET', 'points');
  if (r.status !== 200) return;
  const body = $('points').tBodies[0];
  body.replaceChildren();
  for (const p of r.body.points || []) {
    const tr = el('tr');
    const tick = el('input', { type: 'checkbox', 'aria-label': `run ${p.name} in the program` });
    tick.dataset.name = p.name;
    const go = el('button', { type: 'button' }, `Preview ${p.name}`);
    go.addEventListener('click', () => preview({ point: p.name }));
    const q = p.pose;
    const td = (x) => { const c = el('td'); c.append(x); return c; };
    tr.append(td(tick), el('td', {}, p.name), el('td', {}, q ? `(${f3(q.x)}, ${f3(q.y)}, ${f3(q.z)})` : '—'), td(go));
    body.append(tr);
  }
}
function wirePoints() {
  $('teach').addEventListener('click', async () => {
    const name = $('teach-name').value.trim();
    const r = await call('POST', 'teach', { name });
    say(`teach ${name}`, r);
    loadPoints();
  });
  $('run-program').addEventListener('click', async () => {
    const names = [...document.querySelectorAll('#points input[type=checkbox]:checked')].map((c) => c.dataset.name);
    const dwell = Number($('dwell').value) || 0;
    const r = await call('POST', 'program', { steps: names.map((point) => ({ point, dwell })) });
    say('program', r);
  });
}

// --- status ---------------------------------------------------------------------------------------------
function showStatus(s) {
  const w = $('state-word');
  w.textContent = s.state.word;
  w.className = s.state.word;
  $('state-meaning').textContent = s.state.meaning;
  $('state-way').textContent = s.state.way_out ? `Way out: ${s.state.way_out}` : '';
  const c = s.control;
  $('control-text').textContent = !c ? 'No console holds control: take it to command.'
    : c.yours ? 'This console holds control.' : `Watching: '${c.client}' (${c.address}) holds control.`;
  $('take-control').textContent = c && c.yours ? 'Release control' : 'Take control';
  // lengths against their ranges
  const bars = $('bars');
  bars.replaceChildren();
  (s.lengths || [null, null, null, null]).forEach((l, i) => {
    const [lo, hi] = s.ranges[i];
    const bar = el('div', { class: 'bar', role: 'meter', 'aria-label': `link ${i + 1} length`, 'aria-valuemin': String(lo), 'aria-valuemax': String(hi), 'aria-valuenow': String(l) });
    const fill = el('div', { class: 'fill' });
    const frac = l === null ? 0 : Math.min(1, Math.max(0, (l - lo) / (hi - lo)));
    fill.style.width = `${(frac * 100).toFixed(1)}%`;
    if (l !== null && (l - lo < 0.005 || hi - l < 0.005)) bar.classList.add('near');
    bar.append(fill);
    bars.append(el('span', {}, `link ${i + 1}`), bar, el('span', {}, `${f3(l, 4)} m in [${lo}, ${hi}]`));
  });
  const rows = [];
  const add = (k, v) => rows.push([k, v]);
  add('fault', s.fault || 'none');
  add('status word', s.status_words || '—');
  add('pose', s.pose ? `x ${f3(s.pose.x, 4)}, y ${f3(s.pose.y, 4)}, z ${f3(s.pose.z, 4)} m` : '—');
  add('tilt', s.tilt === null ? '—' : `${f3(s.tilt, 4)} rad`);
  add('turntable', s.turntable === null ? '—' : `${f3(s.turntable, 4)} rad`);
  add('move', s.move ? `move ${s.move.move}: ${(100 * (s.move.progress || 0)).toFixed(0)} %, contour error ${mm(s.move.contour_error)}` : 'none');
  add('jog', s.jog ? `${s.jog.what} by ${s.jog.client}: ${mm(s.jog.travelled)} of ${mm(s.jog.reach)}` : 'none');
  add('program', s.program ? `program ${s.program.program}: step ${s.program.step + 1} of ${s.program.steps}, ${s.program.phase}` : 'none');
  add('moves completed', String(s.moves_completed ?? '—'));
  const L = s.link || {};
  add('link', L.ready ? `ready, ${L.dcu}` : `not ready: ${L.why || '—'}`);
  if (L.samples) add('link quality', `loss ${(100 * L.loss).toFixed(2)} %, round trip ${L.round_trip_s === null ? '—' : (L.round_trip_s * 1e3).toFixed(1) + ' ms'}, the DCU's pace ${L.pace === null ? '—' : L.pace.toFixed(4)}, samples missing ${L.samples.missing}`);
  add('clients', (s.clients || []).map((k) => `${k.name} (${k.address})`).join(', ') || '—');
  add('watching', `${s.watchers} stream(s)`);
  add('station loop', `longest gap ${(s.station.loop_max_gap_s * 1e3).toFixed(1)} ms`);
  const t = el('table');
  for (const [k, v] of rows) { const tr = el('tr'); tr.append(el('td', {}, k), el('td', {}, v)); t.append(tr); }
  $('status-body').replaceChildren(t);
}
async function refresh() {
  const r = await call('GET', 'status');
  if (r.status === 401) return askToken('the station refused the token');
  if (r.status !== 200) {
    $('state-word').textContent = 'lost';
    $('state-word').className = 'lost';
    $('state-meaning').textContent = r.body.error || 'no answer from the station';
    $('state-way').textContent = 'Way out: start tripod station, or check its address';
    C.status = null;
    updateGo();
    return;
  }
  C.status = r.body;
  showStatus(r.body);
  updateGo();
}
function poll() { refresh().finally(() => setTimeout(poll, 250)); }

// --- the log ------------------------------------------------------------------------------------------
function logEvent(m) {
  const d = m.detail || {};
  const when = new Date(m.t * 1000).toISOString().slice(11, 19);
  let text = `${when} ${m.kind}`;
  const li = el('li');
  if (m.kind === 'move') text += d.started ? `: move ${d.move} started by ${d.client}` : `: move ${d.move} ended, ${d.outcome}`;
  else if (m.kind === 'state') text += `: ${d.words || 'idle'}`;
  else if (m.kind === 'control') text += d.client ? `: taken by ${d.client} (${d.address})` : `: released${d.why ? `, ${d.why}` : ''}`;
  else text += `: ${JSON.stringify(d).slice(0, 160)}`;
  li.append(el('span', {}, text));
  if (m.kind === 'fault' || m.kind === 'estop' || (m.kind === 'move' && d.outcome && d.outcome !== 'completed')) li.className = 'bad';
  if (m.kind === 'move' && d.outcome) {
    const b = el('button', { type: 'button' }, `Report of move ${d.move}`);
    b.addEventListener('click', async () => {
      b.disabled = true;
      const r = await call('GET', `moves/${d.move}/report`, undefined, { blob: true });
      b.disabled = false;
      if (!r.blob) return say(`report of move ${d.move}`, r);
      const a = el('a', { href: URL.createObjectURL(r.blob), download: `tripod-move-${d.move}.html` });
      document.body.append(a);
      a.click();
      a.remove();
    });
    li.append(' ', b);
  }
  const log = $('log');
  log.prepend(li);
  while (log.children.length > 300) log.lastChild.remove();
  C.log.push(m);
}

// --- the contour error's live plot: the last 30 s ------------------------------------------------------
function createPlot() {
  const box = $('plot');
  const n = 3000;
  const xs = new Float64Array(n), ys = new Array(n).fill(null);
  let k = 0, count = 0;
  const plot = new uPlot({
    width: Math.max(300, box.clientWidth), height: 110, legend: { show: false }, cursor: { show: false },
    scales: { x: { time: false, range: [-30, 0] }, y: { range: (u, lo, hi) => [0, Math.max(1, (hi || 0) * 1.2)] } },
    axes: [{ size: 28 }, { size: 40 }],
    series: [{}, { stroke: '#1f6fd1', width: 1.5, spanGaps: false }],
  }, [[], []], box);
  function add(tDcu, e) {
    xs[k] = tDcu, ys[k] = e === null || e === undefined ? null : e * 1e3;
    k = (k + 1) % n, count = Math.min(n, count + 1);
  }
  function draw(now) {
    const X = [], Y = [];
    for (let i = 0; i < count; ++i) {
      const j = (k - count + i + n) % n;
      X.push(xs[j] - now), Y.push(ys[j]);
    }
    plot.setData([X, Y]);
  }
  window.addEventListener('resize', () => plot.setSize({ width: Math.max(300, box.clientWidth), height: 110 }));
  return { add, draw };
}

// --- the readout: the latest sample in numbers ------------------------------------------------------------
function showReadout(m) {
  const l = m.measured, p = m.pose;
  $('readout').textContent =
    `sample ${m.seq}  tick ${m.tick}\n` +
    `lengths  l = (${l.map((v) => f3(v, 4)).join(', ')}) m\n` +
    `gripper  M = ${p ? `(${f3(p.x, 4)}, ${f3(p.y, 4)}, ${f3(p.z, 4)}) m   tilt phi = ${f3(p.phi, 4)} rad` : '—'}\n` +
    `forces   F = ${m.forces ? `(${m.forces.map((v) => v.toFixed(0)).join(', ')}) N static estimate (limit ${C.robot.robot.actuator.force_max} N)` : '—'}\n` +
    `turntable ${f3(m.turntable, 4)} rad   contour error ${mm(m.contour_error)}`;
}

// --- start ----------------------------------------------------------------------------------------------
function askToken(why) {
  const d = $('token-dialog');
  $('token-form').onsubmit = (e) => {
    e.preventDefault();
    const t = $('token-input').value.trim();
    if (!/^[0-9a-fA-F]{16,128}$/.test(t)) return;
    setToken(t);
    d.close();
    location.reload();
  };
  if (why) forgetToken();
  if (!d.open) d.showModal();
}

async function start() {
  if (!takeToken()) return askToken();
  let robot = null;
  for (let k = 0; k < 120 && !robot; ++k) {
    const r = await call('GET', 'robot');
    if (r.status === 401) return askToken('the station refused the token');
    if (r.status === 200) robot = r.body;
    else await new Promise((res) => setTimeout(res, 250));
  }
  if (!robot) {
    $('state-meaning').textContent = 'the station did not give its robot';
    return;
  }
  C.robot = robot;
  const legend = $('legend');
  for (const [name, c] of [...FORCE_LEGEND, ['service area', 'rgba(74,144,217,0.5)'], ['previewed path', '#e07b00'], ['driven path', '#1f6fd1']]) {
    const s = el('span', {}, name);
    s.style.setProperty('--c', c);
    legend.append(s);
  }
  C.live = createLive3d($('view'), robot.robot);
  C.live.setArea(robot.mesh);
  C.section = createSection($('section'), robot.robot.derived.service_area_bounds, (p, inside) => {
    setTargetXYZ(p);
    C.section.setTarget(p, inside);
  });
  wireCommands();
  wireTarget();
  wireJog();
  wirePoints();
  setPlane('z');
  setTargetXYZ(targetXYZ());
  const plot = createPlot();
  let lastReadout = 0, lastPlot = 0;
  openStream((m, at) => {
    if (m.type === 'telemetry') {
      C.latest = m;
      // the E-stop's reach: the DCU's first sample in its E-stop after the click, in the DCU's time
      const e = C.estopClick;
      if (e && e.seen === undefined && (m.status & 0x80) && e.tick !== null) {
        e.seen = m.tick;
        e.dcu_s = (m.tick - e.tick) / 1000;
        e.note = `the DCU reported its E-stop ${(e.dcu_s * 1e3).toFixed(0)} ms of its time after the click`;
      }
      C.live.push(m, at);
      if (m.pose) C.section.setGripper([m.pose.x, m.pose.y, m.pose.z]);
      const t = m.tick / 1000;
      plot.add(t, m.contour_error);
      if (at - lastReadout > 100) { lastReadout = at; showReadout(m); updateGo(); }
      if (at - lastPlot > 200) { lastPlot = at; plot.draw(t); }
    } else if (m.type === 'event') {
      logEvent(m);
      if (m.kind === 'teach') loadPoints();
      refresh();
    }
  }, (open) => {
    C.streamOpen = open;
    if (!open) endJog();
  });
  loadPoints();
  poll();
  C.ready = true;
}
start();
