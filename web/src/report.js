// The report page: reads the run's data from the page itself (#tripod-data, written by `tripod report`)
// and draws the paper's figures with Plotly.js and the tripod in 3D with three.js. Nothing is fetched.
import Plotly from 'plotly.js-dist-min';
import { buildTable, lawStats, loadLimit } from './summary.js';
import { createView3d } from './view3d.js';
import { lawLine } from './style.js';

const LINK_COLOURS = ['#e6550d', '#3182bd', '#31a354', '#756bb1'];
const PLOT_CONFIG = { responsive: true, displaylogo: false };

const state = { ready: false, errors: [], figures: [], view: null };
window.tripodReport = state;

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k === 'style') e.style.cssText = v;
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

function figure(parent, id, heading, caption, cls = 'plot') {
  parent.append(el('h2', {}, heading));
  if (caption) parent.append(el('p', { class: 'caption' }, caption));
  const box = el('div', { class: 'figure', id: `${id}-box` });
  const div = el('div', { class: cls, id });
  box.append(div);
  parent.append(box);
  return div;
}

function axis(title, extra = {}) {
  return { title: { text: title }, zeroline: false, showline: true, mirror: true, ticks: 'outside', ...extra };
}

async function plot(div, traces, layout) {
  await Plotly.newPlot(div, traces, { margin: { l: 70, r: 20, t: 50, b: 55 }, ...layout }, PLOT_CONFIG);
  state.figures.push(div.id);
}

// Fig. 3: the service area's planar sections
async function figSections(root, D) {
  const axes = { x: ['y', 'z'], y: ['x', 'z'], z: ['x', 'y'] };
  const idx = { x: 0, y: 1, z: 2 };
  root.append(el('h2', {}, 'Fig. 3 — the service area, planar sections'));
  root.append(el('p', { class: 'caption' },
    'Boundary of the points the gripper M reaches with every link within its length range and every hinge ' +
    'within its cone, over every tilt the base can take; with the start and end points of the moves.'));
  const row = el('div', { class: 'row' });
  const box = el('div', { class: 'figure', id: 'fig3-box' });
  box.append(row);
  root.append(box);
  for (const [k, s] of D.sections.entries()) {
    const [a, b] = axes[s.axis];
    const div = el('div', { class: 'plot', id: `fig3-${s.axis}${k}` });
    row.append(div);
    const traces = s.curves.map((c, i) => ({
      x: c[idx[a]], y: c[idx[b]], type: 'scatter', mode: 'lines', name: i === 0 ? 'boundary' : `boundary ${i + 1}`,
      line: { color: '#1f4e79', width: 2 }, fill: 'toself', fillcolor: 'rgba(70,130,200,0.10)', showlegend: i === 0,
    }));
    // the moves' ends, projected on the plane (once for moves that share them)
    const seen = new Set();
    D.laws.forEach((law, i) => {
      const n = law.t.length - 1;
      const key = [0, n].map((k) => law.p.map((c) => c[k].toFixed(4)).join(',')).join(';');
      if (seen.has(key)) return;
      seen.add(key);
      traces.push({
        x: [law.p[idx[a]][0], law.p[idx[a]][n]], y: [law.p[idx[b]][0], law.p[idx[b]][n]], type: 'scatter', mode: 'markers+text',
        text: ['M0', 'Mk'], textposition: 'top right', name: seen.size === 1 ? 'start M0, end Mk (projected)' : `${law.name}: M0, Mk`,
        marker: { size: 9, symbol: ['circle', 'x'], color: lawLine(law.name, i).color },
      });
    });
    await plot(div, traces, {
      title: { text: `Fig. 3 — service area, section ${s.axis} = ${s.value} m` },
      xaxis: axis(`${a} [m]`), yaxis: axis(`${b} [m]`, { scaleanchor: 'x', scaleratio: 1 }),
      legend: { orientation: 'h', y: -0.18 },
    });
  }
}

// a 2 x 2 grid of per-link plots with one trace per series
function linkGrid(titles, yTitle) {
  const layout = { grid: { rows: 2, columns: 2, pattern: 'independent', ygap: 0.28, xgap: 0.12 }, annotations: [] };
  for (let i = 0; i < 4; ++i) {
    const s = i === 0 ? '' : String(i + 1);
    layout[`xaxis${s}`] = axis('t [s]');
    layout[`yaxis${s}`] = axis(yTitle);
    layout.annotations.push({ text: titles[i], showarrow: false, xref: `x${s} domain`, yref: `y${s} domain`, x: 0.5, y: 1.0, yanchor: 'bottom', font: { size: 13 } });
  }
  return layout;
}
const sub = (i) => (i === 0 ? '' : String(i + 1));

// one quantity per link against time, every law, with a limit at +-limit: a 2 x 2 grid
async function perLinkFigure(div, D, key, limit, limitName, title, panel, yTitle, extra = []) {
  const traces = [...extra];
  D.laws.forEach((law, k) => {
    for (let i = 0; i < 4; ++i)
      traces.push({ x: law.t, y: law[key][i], type: 'scatter', mode: 'lines', name: law.name, legendgroup: law.name,
        showlegend: i === 0, line: lawLine(law.name, k), xaxis: `x${sub(i)}`, yaxis: `y${sub(i)}` });
  });
  const T = Math.max(...D.laws.map((l) => l.t[l.t.length - 1]));
  for (let i = 0; i < 4; ++i)
    for (const s of [1, -1])
      traces.push({ x: [0, T], y: [s * limit, s * limit], type: 'scatter', mode: 'lines', name: limitName, legendgroup: 'limit',
        showlegend: i === 0 && s === 1, line: { color: '#888', dash: 'dash', width: 1 }, xaxis: `x${sub(i)}`, yaxis: `y${sub(i)}` });
  await plot(div, traces, { title: { text: title, y: 0.985 }, margin: { l: 70, r: 20, t: 85, b: 55 }, ...linkGrid([1, 2, 3, 4].map(panel), yTitle) });
}

// Fig. 6: link forces against time, every law
async function figForces(root, D) {
  const title = 'Fig. 6 — link forces against time', fmax = D.robot.actuator.force_max;
  const div = figure(root, 'fig6', title,
    'Forces F1..F4 [N] that realise each law (inverse dynamics of eq. 3, with the payload); F > 0 extends the link. ' +
    `Dashed: the actuators' limit ±${fmax} N. Dotted, where the run has it: the paper's case as written.`, 'plot tall');
  await perLinkFigure(div, D, 'F', fmax, 'force limit', title, (i) => `link ${i}: F${i}`, 'F [N]');
}

// rod rates against time: the sign analysis of eqs. 6-12
async function figRates(root, D) {
  const title = 'Rod rates against time (eqs. 6–12)';
  const a = D.robot.actuator;
  const div = figure(root, 'fig-rates', title,
    "Rates dl1..dl4 [m/s] of every law; where a curve crosses zero the rod reverses. Dashed: the rods' unloaded speed. " +
    'Dotted, in each law\'s colour: the load-dependent limit the planner holds it to, on the side the rod moves ' +
    `(${a.speed_unloaded} m/s unloaded, falling linearly with the force against the motion to ${a.speed_full_load} m/s at ${a.force_max} N).`, 'plot tall');
  const extra = [];
  D.laws.forEach((law, k) => {
    for (let i = 0; i < 4; ++i) {
      const y = loadLimit(law.dl[i], law.F[i], a);
      if (!y.some((v) => v !== null)) continue;
      const line = { ...lawLine(law.name, k), dash: 'dot', width: 1 };
      extra.push({ x: law.t, y, type: 'scatter', mode: 'lines', name: `${law.name}: load-dependent limit`, legendgroup: `${law.name}-limit`,
        showlegend: i === 0, line, xaxis: `x${sub(i)}`, yaxis: `y${sub(i)}` });
    }
  });
  await perLinkFigure(div, D, 'dl', a.speed_unloaded, 'unloaded speed', title, (i) => `rod ${i}: dl${i}/dt`, 'dl/dt [m/s]', extra);
}

// Fig. 8: the gripper's paths in 3D inside the service area
async function figPaths(root, D) {
  const div = figure(root, 'fig8', 'Fig. 8 — gripper paths of the laws',
    'Path of the gripper M under each law, inside the translucent service area (drag to turn).', 'plot tall');
  const traces = [];
  const m = D.mesh;
  if (m.f.length) {
    const x = [], y = [], z = [], i = [], j = [], k = [];
    for (let n = 0; n < m.v.length; n += 3) x.push(m.v[n]), y.push(m.v[n + 1]), z.push(m.v[n + 2]);
    for (let n = 0; n < m.f.length; n += 3) i.push(m.f[n]), j.push(m.f[n + 1]), k.push(m.f[n + 2]);
    traces.push({ type: 'mesh3d', x, y, z, i, j, k, opacity: 0.12, color: '#4a90d9', name: 'service area', showlegend: true, hoverinfo: 'skip', flatshading: false });
  }
  D.laws.forEach((law, n) => {
    const ln = lawLine(law.name, n, 6);
    traces.push({ type: 'scatter3d', mode: 'lines', x: law.p[0], y: law.p[1], z: law.p[2], name: law.name, line: { color: ln.color, width: 6, dash: ln.dash === 'dot' ? 'dot' : 'solid' } });
    const e = law.t.length - 1;
    traces.push({ type: 'scatter3d', mode: 'markers', x: [law.p[0][0], law.p[0][e]], y: [law.p[1][0], law.p[1][e]], z: [law.p[2][0], law.p[2][e]],
      name: `${law.name} M0, Mk`, showlegend: false, marker: { size: 4, color: ln.color } });
  });
  await plot(div, traces, {
    title: { text: 'Fig. 8 — gripper paths of the laws' },
    scene: { xaxis: { title: { text: 'x [m]' } }, yaxis: { title: { text: 'y [m]' } }, zaxis: { title: { text: 'z [m]' } }, aspectmode: 'data',
      camera: { eye: { x: 1.6, y: -1.4, z: 0.9 } } },
    margin: { l: 0, r: 0, t: 40, b: 0 }, legend: { x: 0, y: 1 },
  });
}

// Fig. 9: program against simulated link lengths (the closed loop)
async function figClosedLoop(root, D) {
  const c = D.closed_loop;
  const div = figure(root, 'fig9', 'Fig. 9 — program against simulated link lengths',
    c ? `Closed loop (${c.label}): the program the DCU follows (dashed) and the lengths its potentiometers measure ` +
        '(solid), through the simulated drives; below, the contour error.' : '', 'plot tall');
  if (!c) {
    div.className = 'empty';
    div.textContent = 'This run has no closed-loop simulation (tripod simulate --report, or tripod demo, makes one).';
    return;
  }
  const traces = [];
  for (let i = 0; i < 4; ++i) {
    traces.push({ x: c.t, y: c.program[i], type: 'scatter', mode: 'lines', name: `program l${i + 1}`, legendgroup: `l${i + 1}`, line: { color: LINK_COLOURS[i], dash: 'dash', width: 2 }, xaxis: 'x', yaxis: 'y' });
    traces.push({ x: c.t, y: c.measured[i], type: 'scatter', mode: 'lines', name: `measured l${i + 1}`, legendgroup: `l${i + 1}`, line: { color: LINK_COLOURS[i], width: 1.5 }, xaxis: 'x', yaxis: 'y' });
    // the difference, too small to see on the lengths' scale
    traces.push({ x: c.t, y: c.measured[i].map((v, k) => (v === null || c.program[i][k] === null ? null : (v - c.program[i][k]) * 1e3)), type: 'scatter', mode: 'lines',
      name: `measured − program l${i + 1}`, legendgroup: `l${i + 1}`, showlegend: false, line: { color: LINK_COLOURS[i], width: 1.2 }, xaxis: 'x2', yaxis: 'y2' });
  }
  if (c.contour_error.length)
    traces.push({ x: c.t, y: c.contour_error.map((e) => (e === null ? null : e * 1e3)), type: 'scatter', mode: 'lines', name: 'contour error', line: { color: '#444', width: 1.5 }, xaxis: 'x3', yaxis: 'y3' });
  await plot(div, traces, {
    title: { text: `Fig. 9 — program against simulated link lengths (${c.label})` },
    xaxis: axis('', { anchor: 'y', domain: [0, 1] }), yaxis: axis('l [m]', { domain: [0.56, 1] }),
    xaxis2: axis('', { anchor: 'y2', matches: 'x' }), yaxis2: axis('Δl [mm]', { domain: [0.3, 0.5] }),
    xaxis3: axis('t [s]', { anchor: 'y3', matches: 'x' }), yaxis3: axis('contour [mm]', { domain: [0, 0.22] }),
    legend: { orientation: 'h', y: -0.12 },
  });
}

function header(root, D) {
  root.append(el('h1', {}, D.title || 'tripod report'));
  const g = D.robot.geometry;
  root.append(el('p', { class: 'meta' },
    `From ${D.source} · generated ${D.generated} · robot '${D.robot.name}': OB ${g.OB} m, OA ${g.OA} m, OK ${g.OK} m, DK ${g.DK} m · ` +
    `service area ${D.robot.derived.service_area_volume_m3.toFixed(4)} m³ · SI units throughout`));
  if (D.notes && D.notes.length) {
    const ul = el('ul', { class: 'notes' });
    for (const n of D.notes) ul.append(el('li', {}, n));
    root.append(ul);
  }
}

async function main() {
  const D = JSON.parse(document.getElementById('tripod-data').textContent);
  state.data = D;
  const root = document.getElementById('app');
  root.textContent = '';
  header(root, D);
  if (D.laws.length) {
    root.append(el('h2', {}, 'The moves side by side'));
    root.append(el('p', { class: 'caption' }, 'Counted from the sampled trajectories; feasibility from the planner where the run recorded it.'));
    root.append(buildTable(D.laws.map((l) => lawStats(l)), D.plans));
  }
  // the 3D view
  root.append(el('h2', {}, 'The tripod in 3D'));
  root.append(el('p', { class: 'caption' },
    'Links 1–3 from the tilting base to the gripper M, link 4 from the turntable to the base; the translucent volume is ' +
    "the service area. Colours of the links: their force against the actuators' limit. Drag to turn, scroll to zoom."));
  const box3d = el('div', { class: 'figure', id: 'view3d' });
  root.append(box3d);
  const moves = D.laws.length ? D.laws : [];
  state.view = createView3d(box3d, D, moves);
  state.figures.push('view3d');
  if (D.sections.length) await figSections(root, D);
  if (D.laws.length) {
    await figForces(root, D);
    await figPaths(root, D);
  }
  await figClosedLoop(root, D);
  if (D.laws.length) await figRates(root, D);
  if (D.text) {
    root.append(el('h2', {}, 'The run as printed'));
    root.append(el('pre', { class: 'text' }, D.text));
  }
  state.ready = true;
}

main().catch((e) => {
  state.errors.push(String(e && e.stack ? e.stack : e));
  console.error(e);
  const p = document.createElement('p');
  p.textContent = `The report could not be drawn: ${e}`;
  document.getElementById('app').append(p);
});
