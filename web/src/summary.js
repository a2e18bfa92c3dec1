// The table of moves side by side: figures counted from each sampled trajectory, and the planner's
// verdict where the run recorded its plans (plans.json).

// rates this small count as rest (the ends of a move) [m/s]
const REST = 1e-9;
// A measured move (a law named "measured ...": the DCU's telemetry, or the simulated machine's sensors)
// has noise on its rates: they are averaged over MEASURED_WINDOW samples (centred), and a rod reverses
// only where that average passes from beyond +MEASURED_BAND to beyond -MEASURED_BAND or back. Rates or
// forces it does not have (null: the telemetry carries lengths only) are not measured, not zero.
export const MEASURED_WINDOW = 5, MEASURED_BAND = 1e-3;

export function isMeasured(law) {
  return /^measured/.test(law.name);
}

// the centred moving average of v over w samples (null where a sample in the window is null)
function smooth(v, w) {
  const h = Math.floor(w / 2), out = new Array(v.length).fill(null);
  for (let k = 0; k < v.length; ++k) {
    let sum = 0, n = 0, bad = false;
    for (let j = Math.max(0, k - h); j <= Math.min(v.length - 1, k + h); ++j) {
      if (v[j] === null) bad = true;
      else sum += v[j], ++n;
    }
    out[k] = bad || n === 0 ? null : sum / n;
  }
  return out;
}

export function lawStats(law) {
  const n = law.t.length;
  const measured = isMeasured(law);
  const s = { name: law.name, measured, T: law.t[n - 1] - law.t[0], travel: [0, 0, 0, 0], changes: [0, 0, 0, 0], peakSpeed: [0, 0, 0, 0], peakForce: [0, 0, 0, 0] };
  const band = measured ? MEASURED_BAND : REST;
  for (let i = 0; i < 4; ++i) {
    const l = law.l[i], F = law.F[i];
    const dl = measured ? smooth(law.dl[i], MEASURED_WINDOW) : law.dl[i];
    let last = 0;  // sign of the last rate beyond the band
    let rates = 0, forces = 0;
    for (let k = 0; k < n; ++k) {
      if (k > 0) s.travel[i] += Math.abs(l[k] - l[k - 1]);
      const v = dl[k];
      if (v !== null) {
        ++rates;
        s.peakSpeed[i] = Math.max(s.peakSpeed[i], Math.abs(v));
        if (Math.abs(v) > band) {
          const sg = Math.sign(v);
          if (last !== 0 && sg !== last) s.changes[i] += 1;
          last = sg;
        }
      }
      if (F[k] !== null) ++forces, s.peakForce[i] = Math.max(s.peakForce[i], Math.abs(F[k]));
    }
    if (!rates) s.peakSpeed[i] = null, s.changes[i] = null;
    if (!forces) s.peakForce[i] = null;
  }
  s.totalTravel = s.travel.reduce((a, b) => a + b, 0);
  return s;
}

// the load-dependent speed limit a rod may use at each sample of a law, on the side it moves: the
// unloaded speed falling linearly with the force against the motion to the full-load speed at force_max
// (as the planner has it: speed_limit in analysis.cpp); null where the rod is at rest or the force unknown
export function loadLimit(dl, F, a) {
  return dl.map((v, k) => {
    if (v === null || F[k] === null || Math.abs(v) <= 1e-9) return null;
    const sg = Math.sign(v), load = Math.min(1, Math.max(0, (F[k] * sg) / a.force_max));
    return sg * (a.speed_unloaded - (a.speed_unloaded - a.speed_full_load) * load);
  });
}

const NOT_MEASURED = 'not measured';

function cell(row, text, cls) {
  const td = document.createElement('td');
  td.textContent = text;
  if (cls) td.className = cls;
  row.append(td);
}

export function buildTable(stats, plans) {
  const byLaw = new Map();
  if (Array.isArray(plans)) for (const p of plans) if (p && p.law) byLaw.set(p.law, p);
  const table = document.createElement('table');
  table.className = 'summary';
  table.id = 'summary';
  const head = table.createTHead().insertRow();
  for (const h of ['', ...stats.map((s) => s.name)]) {
    const th = document.createElement('th');
    th.textContent = h;
    head.append(th);
  }
  const body = table.createTBody();
  const row = (name, f, cls) => {
    const r = body.insertRow();
    cell(r, name);
    for (const s of stats) {
      const v = f(s);
      cell(r, v, cls ? cls(s) : undefined);
    }
  };
  row('T [s]', (s) => s.T.toFixed(3));
  for (let i = 0; i < 4; ++i) row(`rod ${i + 1} travel [m]`, (s) => s.travel[i].toFixed(4));
  row('total travel [m]', (s) => s.totalTravel.toFixed(4));
  row('sign changes (rods 1 2 3 4)', (s) => (s.changes.every((c) => c === null) ? NOT_MEASURED : s.changes.map((c) => (c === null ? '—' : c)).join(' ')));
  for (let i = 0; i < 4; ++i) row(`rod ${i + 1} peak speed [m/s]`, (s) => (s.peakSpeed[i] === null ? NOT_MEASURED : s.peakSpeed[i].toFixed(4)));
  for (let i = 0; i < 4; ++i) row(`link ${i + 1} peak force [N]`, (s) => (s.peakForce[i] === null ? NOT_MEASURED : s.peakForce[i].toFixed(0)));
  if (byLaw.size) {
    const verdict = (s) => byLaw.get(s.name);
    row('feasible (planner)', (s) => (verdict(s) ? (verdict(s).feasible ? 'yes' : 'no') : '—'),
      (s) => (verdict(s) ? (verdict(s).feasible ? 'good' : 'bad') : undefined));
    row('least feasible T [s]', (s) => {
      const p = verdict(s);
      return p && p.least_T !== null && p.least_T !== undefined ? Number(p.least_T).toFixed(3) : '—';
    });
  }
  const wrap = document.createElement('div');
  wrap.append(table);
  if (stats.some((s) => s.measured)) {
    const note = document.createElement('p');
    note.className = 'note';
    note.textContent = `Measured moves: rates averaged over ${MEASURED_WINDOW} samples; a rod reverses where that average passes from beyond ` +
      `+${MEASURED_BAND * 1e3} mm/s to beyond −${MEASURED_BAND * 1e3} mm/s (or back), so that noise about rest is not counted; ` +
      `"${NOT_MEASURED}" where the run has no such figure (the DCU's telemetry carries lengths only).`;
    wrap.append(note);
  }
  for (const s of stats) {
    const p = byLaw.get(s.name);
    if (!p || !p.violations || !p.violations.length) continue;
    const ul = document.createElement('ul');
    ul.className = 'violations';
    for (const v of p.violations) {
      const li = document.createElement('li');
      li.textContent = `${s.name}: ${v.message}`;
      ul.append(li);
    }
    wrap.append(ul);
  }
  return wrap;
}
