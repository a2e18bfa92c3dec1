// The browser test of the visual report: runs `tripod demo`, `tripod plan --report` and
// `tripod simulate --report`, opens each page in Debian's headless Chromium (playwright-core) and checks
// that every figure rendered with data (not blank, no console errors, nothing fetched), that the 3D
// view follows its time slider, law selector and play button, and saves a screenshot.
// Usage: node test/report_test.mjs --tripod BIN --work DIR
import { spawnSync } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { decodePng, difference, launch, openReport, pixelStats } from './browser.mjs';

const args = Object.fromEntries(process.argv.slice(2).reduce((a, v, i, all) => (i % 2 ? a : [...a, [v.replace(/^--/, ''), all[i + 1]]]), []));
if (!args.tripod || !args.work) {
  console.error('usage: node test/report_test.mjs --tripod BIN --work DIR');
  process.exit(2);
}
const work = args.work;
rmSync(work, { recursive: true, force: true });
mkdirSync(work, { recursive: true });

let failures = 0, checks = 0;
function check(ok, what) {
  ++checks;
  if (ok) console.log(`  ok   ${what}`);
  else {
    ++failures;
    console.log(`  FAIL ${what}`);
  }
}

function tripod(...argv) {
  const r = spawnSync(args.tripod, argv, { encoding: 'utf8', maxBuffer: 64 << 20 });
  if (r.status !== 0) throw new Error(`tripod ${argv.join(' ')} exited ${r.status}: ${r.stderr.trim()}`);
  return r.stdout;
}

// a trajectory CSV, parsed here independently of the page
function readCsv(file) {
  const [head, ...rows] = readFileSync(file, 'utf8').trim().split('\n');
  const names = head.split(',');
  const cols = Object.fromEntries(names.map((n) => [n, []]));
  for (const r of rows) r.split(',').forEach((v, i) => cols[names[i]].push(Number(v)));
  return cols;
}
function interp(cols, name, t) {
  const ts = cols.t;
  let k = 0;
  while (k + 2 < ts.length && ts[k + 1] <= t) ++k;
  const w = (t - ts[k]) / (ts[k + 1] - ts[k]);
  return cols[name][k] + (cols[name][k + 1] - cols[name][k]) * w;
}

const PLOTS_2D = (ids) => ids.filter((id) => id !== 'view3d' && id !== 'fig8');

// every figure: traces with points, and pixels drawn
async function checkFigures(page, expected, label) {
  const ids = await page.evaluate(() => window.tripodReport.figures);
  for (const id of expected) check(ids.some((x) => x === id || x.startsWith(`${id}-`)), `${label}: figure ${id} drawn`);
  for (const id of ids.filter((x) => x !== 'view3d')) {
    const info = await page.evaluate((id) => {
      const gd = document.getElementById(id);
      const pts = (gd.data || []).reduce((n, t) => n + (t.x ? t.x.length : 0), 0);
      return { traces: (gd.data || []).length, points: pts, svgTraces: gd.querySelectorAll('.scatterlayer .trace').length, gl: gd.querySelectorAll('canvas').length };
    }, id);
    check(info.traces > 0 && info.points > 0, `${label}: ${id} has ${info.traces} traces, ${info.points} points`);
    if (PLOTS_2D([id]).length) check(info.svgTraces > 0, `${label}: ${id} drew ${info.svgTraces} line layers`);
    const shot = pixelStats(decodePng(await (await page.$(`#${id}`)).screenshot()));
    check(shot.drawn > 0.03 && shot.distinct > 40, `${label}: ${id} not blank (${(100 * shot.drawn).toFixed(1)} % drawn, ${shot.distinct} colours)`);
  }
}

function checkClean(log, errors, label) {
  check(log.pageErrors.length === 0, `${label}: no exceptions${log.pageErrors.length ? ': ' + log.pageErrors[0] : ''}`);
  check(log.consoleErrors.length === 0, `${label}: no console errors${log.consoleErrors.length ? ': ' + log.consoleErrors[0] : ''}`);
  check(log.external.length === 0, `${label}: nothing fetched${log.external.length ? ': ' + log.external[0] : ''}`);
  check(errors.length === 0, `${label}: the page reports no errors${errors.length ? ': ' + errors[0] : ''}`);
}

// the summary's figures, on data made here: a measured move's noise about rest is not a reversal, what
// the telemetry does not carry is not measured, and the rod-rate plot's load-dependent limit by hand
{
  const { lawStats, loadLimit } = await import('../src/summary.js');
  const n = 400, t = [...Array(n).keys()].map((k) => k * 0.01);
  // one true reversal at the middle, and +-0.3 mm/s of alternating noise on every sample
  const rate = t.map((x, k) => 0.02 * Math.sin((Math.PI * x) / (t[n - 1] / 2)) * (x > 0.5 && x < 3.5 ? 1 : 0) + (k % 2 ? 3e-4 : -3e-4));
  const law = (name, dl, F) => ({ name, t, l: [0, 1, 2, 3].map(() => t.map(() => 1.4)), dl: [0, 1, 2, 3].map(() => dl), F: [0, 1, 2, 3].map(() => F) });
  const measured = lawStats(law('measured', rate, t.map(() => 100)));
  const planned = lawStats(law('link-sine', rate, t.map(() => 100)));
  check(measured.changes[0] === 1, `summary: a measured rate's noise about rest is not counted (${measured.changes[0]} reversal)`);
  check(planned.changes[0] > 100, `summary: the same rates as a planned law's, every crossing counted (${planned.changes[0]})`);
  const none = lawStats(law('measured (telemetry)', t.map(() => null), t.map(() => null)));
  check(none.peakSpeed.every((v) => v === null) && none.changes.every((v) => v === null) && none.peakForce.every((v) => v === null),
    'summary: rates and forces the telemetry does not carry are not measured (not 0)');
  const a = { force_max: 2300, speed_unloaded: 0.065, speed_full_load: 0.045 };
  const lim = loadLimit([0.03, -0.02, 0, 0.01, 0.01], [1150, 1150, 500, -400, 5000], a);
  check(Math.abs(lim[0] - 0.055) < 1e-12 && lim[1] === -0.065 && lim[2] === null && lim[3] === 0.065 && Math.abs(lim[4] - 0.045) < 1e-12,
    `summary: the load-dependent limit by hand (${lim.join(', ')})`);
}

const browser = await launch();
try {
  // 1. the main job's report
  console.log('tripod demo');
  const out = join(work, 'demo');
  tripod('demo', '--out', out);
  const file = join(out, 'report.html');
  check(existsSync(file), 'demo wrote out/report.html');
  const html = readFileSync(file, 'utf8');
  check(!/<script[^>]+src=/i.test(html) && !/<link[^>]+href=/i.test(html), 'the page loads no script or style from elsewhere');
  const { page, log } = await openReport(browser, file);
  const errors = await page.evaluate(() => window.tripodReport.errors);
  checkClean(log, errors, 'demo');
  await checkFigures(page, ['view3d', 'fig3', 'fig6', 'fig8', 'fig9', 'fig-rates'], 'demo');

  // a blank element fails the same test: the check can tell
  await page.evaluate(() => {
    const d = document.createElement('div');
    d.id = 'blank-probe';
    d.style.cssText = 'width:600px;height:300px;background:#fff';
    document.body.append(d);
  });
  const blank = pixelStats(decodePng(await (await page.$('#blank-probe')).screenshot()));
  check(!(blank.drawn > 0.03 && blank.distinct > 40), `a blank element is seen as blank (${(100 * blank.drawn).toFixed(1)} % drawn)`);

  // the data on the page is the CSV's
  const csv = readCsv(join(out, 'line-cubic.csv'));
  const law = await page.evaluate(() => {
    const l = window.tripodReport.data.laws.find((x) => x.name === 'line-cubic');
    return { n: l.t.length, z: l.p[2], F4: l.F[3] };
  });
  check(law.n === csv.t.length, `line-cubic: ${law.n} samples on the page, ${csv.t.length} in the CSV`);
  const worst = Math.max(...csv.z.map((v, k) => Math.abs(v - law.z[k])), ...csv.F4.map((v, k) => Math.abs(v - law.F4[k]) / 2300));
  check(worst < 1e-6, `line-cubic: z and F4 on the page match the CSV (worst ${worst.toExponential(1)})`);

  // the table against the planner's figures (run.json): rod travel within 1 mm, sign changes equal
  const plans = JSON.parse(readFileSync(join(out, 'run.json'), 'utf8')).plans;
  const table = await page.evaluate(() => {
    const t = document.getElementById('summary');
    const rows = [...t.tBodies[0].rows].map((r) => [...r.cells].map((c) => c.textContent));
    const head = [...t.tHead.rows[0].cells].map((c) => c.textContent);
    return { head, rows };
  });
  for (const p of plans) {
    const col = table.head.indexOf(p.law);
    const travel = [1, 2, 3, 4].map((i) => Number(table.rows.find((r) => r[0] === `rod ${i} travel [m]`)[col]));
    const signs = table.rows.find((r) => r[0].startsWith('sign changes'))[col];
    const dt = Math.max(...travel.map((v, i) => Math.abs(v - p.rod_travel[i])));
    check(col > 0 && dt < 1e-3, `${p.law}: the table's rod travel matches the planner's (worst ${dt.toFixed(5)} m)`);
    check(signs === p.sign_changes.join(' '), `${p.law}: sign changes ${signs} as the planner found (${p.sign_changes.join(' ')})`);
  }

  // the 3D view: the slider moves the tripod to the CSV's pose at that time
  const view = await page.$('#view3d canvas');
  const before = decodePng(await view.screenshot());
  const s0 = await page.evaluate(() => window.tripodReport.view.state());
  await page.$eval('#time-slider', (e) => {
    e.value = '500';
    e.dispatchEvent(new Event('input', { bubbles: true }));
  });
  await page.waitForTimeout(200);
  const s1 = await page.evaluate(() => window.tripodReport.view.state());
  const after = decodePng(await view.screenshot());
  const ls = readCsv(join(out, `${s1.law}.csv`));
  check(Math.abs(s1.t - s1.T / 2) < 1e-9 && s1.t !== s0.t, `slider to the middle: t = ${s1.t.toFixed(3)} s of ${s1.T.toFixed(3)} s`);
  const dM = Math.max(...['x', 'y', 'z'].map((c, i) => Math.abs(s1.M[i] - interp(ls, c, s1.t))));
  check(dM < 1e-5, `the gripper is at the CSV's M(t) (off by ${dM.toExponential(1)} m)`);
  const phi = interp(ls, 'phi', s1.t), OA = await page.evaluate(() => window.tripodReport.data.robot.geometry.OA);
  const dA = Math.hypot(s1.A[1] + OA * Math.sin(phi), s1.A[2] - OA * Math.cos(phi));
  check(dA < 1e-5 && Math.hypot(...s1.gripper.map((v, i) => v - s1.M[i])) < 1e-9, `the base's hinge A and the gripper drawn where the pose puts them (A off by ${dA.toExponential(1)} m)`);
  const moved = difference(before, after);
  check(moved > 0.002, `the picture changed with the slider (${(100 * moved).toFixed(2)} % of pixels)`);

  // the law selector
  await page.selectOption('#law-select', { label: 'line-cubic' });
  await page.waitForTimeout(100);
  const s2 = await page.evaluate(() => window.tripodReport.view.state());
  const lc = readCsv(join(out, 'line-cubic.csv'));
  const dM2 = Math.max(...['x', 'y', 'z'].map((c, i) => Math.abs(s2.M[i] - interp(lc, c, s2.t))));
  check(s2.law === 'line-cubic' && dM2 < 1e-5, `law selector: line-cubic at t = ${s2.t.toFixed(3)} s, gripper on its path (off by ${dM2.toExponential(1)} m)`);

  // play and pause
  await page.click('#play');
  const playedFrom = Date.now();
  await page.waitForFunction((t0) => window.tripodReport.view.state().t > t0 + 0.2, s2.t, { timeout: 20000 }).catch(() => {});
  const waited = (Date.now() - playedFrom) / 1000;
  const s3 = await page.evaluate(() => window.tripodReport.view.state());
  await page.click('#play');
  const s4 = await page.evaluate(() => window.tripodReport.view.state());
  await page.waitForTimeout(400);
  const s5 = await page.evaluate(() => window.tripodReport.view.state());
  check(s3.t > s2.t + 0.2 && s3.playing, `play: the move advanced ${(s3.t - s2.t).toFixed(3)} s in ${waited.toFixed(2)} s`);
  check(!s5.playing && s5.t === s4.t, 'pause: the move stands still');

  const shot = join(work, 'report_screenshot.png');
  await page.screenshot({ path: shot, fullPage: true });
  check(existsSync(shot), `screenshot -> ${shot}`);
  await page.close();

  // 2. `tripod report --from` on the same folder gives the same figures
  console.log('tripod report --from');
  tripod('report', '--from', out, '--out', join(work, 'again.html'));
  {
    const { page, log } = await openReport(browser, join(work, 'again.html'));
    checkClean(log, await page.evaluate(() => window.tripodReport.errors), 'report --from');
    await checkFigures(page, ['view3d', 'fig3', 'fig6', 'fig8', 'fig9', 'fig-rates'], 'report --from');
    await page.close();
  }

  // 3. one planned move, and one simulated
  console.log('tripod plan --report, tripod simulate --report');
  tripod('plan', '--from', '1.4,1.5,1.352,0.903', '--to', '0.1,1.4,0.2', '--law', 'line-soft', '--payload', '15', '--report', join(work, 'plan.html'));
  {
    const { page, log } = await openReport(browser, join(work, 'plan.html'));
    checkClean(log, await page.evaluate(() => window.tripodReport.errors), 'plan');
    await checkFigures(page, ['view3d', 'fig3', 'fig6', 'fig8', 'fig-rates'], 'plan');
    const empty = await page.evaluate(() => document.getElementById('fig9').textContent);
    check(/no closed-loop/.test(empty), 'plan: Fig. 9 says there is no closed loop');
    await page.close();
  }
  const sim = JSON.parse(tripod('simulate', '--from', '1.4,1.5,1.352,0.903', '--to', '0.1,1.4,0.2', '--law', 'line-cubic', '--payload', '15',
    '--yaw', '0.5', '--report', join(work, 'simulate.html'), '--json'));
  {
    const { page, log } = await openReport(browser, join(work, 'simulate.html'));
    checkClean(log, await page.evaluate(() => window.tripodReport.errors), 'simulate');
    await checkFigures(page, ['view3d', 'fig3', 'fig6', 'fig8', 'fig9', 'fig-rates'], 'simulate');
    const laws = await page.evaluate(() => window.tripodReport.data.laws.map((l) => l.name));
    check(laws.length === 2 && laws[1] === 'measured', `simulate: program and measured moves (${laws.join(', ')})`);
    // the summary: the measured move's reversals as the program's (not its noise), and the rod-rate plot
    // with each law's load-dependent limit
    const changes = await page.evaluate(() => [...document.querySelectorAll('#summary tr')].find((r) => /sign changes/.test(r.cells[0].textContent))
      .cells[2].textContent + ' | ' + [...document.querySelectorAll('#summary tr')].find((r) => /sign changes/.test(r.cells[0].textContent)).cells[1].textContent);
    const [mc, pc] = changes.split(' | ').map((x) => x.split(' ').map(Number));
    check(mc.every((c, i) => Math.abs(c - pc[i]) <= 1), `simulate: the measured move's sign changes ${mc.join(' ')} against the program's ${pc.join(' ')}`);
    const limits = await page.evaluate(() => document.getElementById('fig-rates').data.filter((d) => /load-dependent limit/.test(d.name)).length);
    check(limits >= 4, `simulate: the rod-rate plot draws the load-dependent limit (${limits} traces)`);
    // the measured move turns the turntable: at its end the gripper is where the simulation put it in the world
    await page.selectOption('#law-select', { label: 'measured' });
    await page.evaluate(() => window.tripodReport.view.setTime(1e9));
    const e = await page.evaluate(() => window.tripodReport.view.state());
    const dw = Math.max(...e.gripperWorld.map((v, i) => Math.abs(v - sim.world_final[i])));
    check(Math.abs(e.yaw - sim.yaw) < 1e-6 && dw < 1e-5,
      `simulate: turntable at ${e.yaw.toFixed(4)} rad (run ${sim.yaw.toFixed(4)}), gripper in the world off by ${dw.toExponential(1)} m`);
    await page.close();
  }
} catch (e) {
  ++failures;
  console.log(`  FAIL ${e.stack || e}`);
} finally {
  await browser.close();
}
writeFileSync(join(work, 'result.txt'), `${checks - failures} of ${checks} checks passed\n`);
console.log(`${checks - failures} of ${checks} checks passed`);
process.exit(failures ? 1 : 0);
