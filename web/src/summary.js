// The table of moves side by side: figures counted from each sampled trajectory, and the planner's
// verdict where the run recorded its plans (plans.json).

// rates this small count as rest (the ends of a move) [m/s]
const REST = 1e-9;

export function lawStats(law) {
  const n = law.t.length;
  const s = { name: law.name, T: law.t[n - 1] - law.t[0], travel: [0, 0, 0, 0], changes: [0, 0, 0, 0], peakSpeed: [0, 0, 0, 0], peakForce: [0, 0, 0, 0] };
  for (let i = 0; i < 4; ++i) {
    const l = law.l[i], dl = law.dl[i], F = law.F[i];
    let last = 0;  // sign of the last rate that was not rest
    for (let k = 0; k < n; ++k) {
      if (k > 0) s.travel[i] += Math.abs(l[k] - l[k - 1]);
      const v = dl[k];
      if (v !== null) {
        s.peakSpeed[i] = Math.max(s.peakSpeed[i], Math.abs(v));
        if (Math.abs(v) > REST) {
          const sg = Math.sign(v);
          if (last !== 0 && sg !== last) s.changes[i] += 1;
          last = sg;
        }
      }
      if (F[k] !== null) s.peakForce[i] = Math.max(s.peakForce[i], Math.abs(F[k]));
    }
  }
  s.totalTravel = s.travel.reduce((a, b) => a + b, 0);
  return s;
}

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
  row('sign changes (rods 1 2 3 4)', (s) => s.changes.join(' '));
  for (let i = 0; i < 4; ++i) row(`rod ${i + 1} peak speed [m/s]`, (s) => s.peakSpeed[i].toFixed(4));
  for (let i = 0; i < 4; ++i) row(`link ${i + 1} peak force [N]`, (s) => s.peakForce[i].toFixed(0));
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
