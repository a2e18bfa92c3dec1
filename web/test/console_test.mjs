// The console in Debian's Chromium (playwright-core), as a person uses it, against tripod station on
// tripod dcu-sim over UDP on 127.0.0.1: buttons found by their accessible names and clicked, targets
// clicked in the service area's section, the machine's answer checked through the station's API and
// tripod status. Reports the drawing rate and the telemetry-to-screen latency the page measures, and
// takes the console's screenshots (idle, previewing, moving, in a fault).
// Usage: node console_test.mjs --tripod BIN --work DIR [--shots DIR]
import { readFileSync, readdirSync, writeFileSync, mkdirSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { launch, decodePng, pixelStats } from './browser.mjs';
import { startStation, waitFor } from './station_harness.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const arg = (k) => { const i = process.argv.indexOf(k); return i > 0 ? process.argv[i + 1] : null; };
const tripod = arg('--tripod'), work = arg('--work'), shots = arg('--shots') || join(work, 'shots');
if (!tripod || !work) { console.error('usage: node console_test.mjs --tripod BIN --work DIR [--shots DIR]'); process.exit(2); }
mkdirSync(shots, { recursive: true });

const failures = [], figures = {};
let current = '';
function check(cond, what) {
  if (!cond) { failures.push(`${current}: ${what}`); console.log(`  FAIL ${what}`); } else console.log(`  ok   ${what}`);
  return cond;
}
async function step(name, fn) {
  current = name;
  console.log(`- ${name}`);
  try { await fn(); } catch (e) { failures.push(`${name}: ${e.stack || e}`); console.log(`  FAIL ${e.stack || e}`); }
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const h = await startStation(tripod, join(work, 'station'));
const browser = await launch();
const pageErrors = [];
async function openConsole(viewport = { width: 1280, height: 800 }, opts = {}) {
  const ctx = await browser.newContext({ viewport, ...opts });
  const page = await ctx.newPage();
  page.on('pageerror', (e) => pageErrors.push(String(e)));
  // nothing but the station: any other address is refused and recorded
  const external = [];
  await page.route('**/*', (route) => {
    const u = route.request().url();
    if (u.startsWith(h.url) || u.startsWith('data:') || u.startsWith('blob:')) return route.continue();
    external.push(u);
    return route.abort();
  });
  page.external = external;
  await page.goto(h.consoleUrl);
  await page.waitForFunction(() => window.tripodConsole && window.tripodConsole.ready, null, { timeout: 60000 });
  // (settled: its first frames drawn, the shaders compiled)
  await page.waitForFunction(() => window.tripodConsole.live.stats().settled, null, { timeout: 60000 });
  return page;
}
const button = (page, name) => page.getByRole('button', { name, exact: true });
const status = async () => (await h.api('GET', 'status')).body;
async function waitMoveEnd(n, timeout = 60000) {
  return waitFor(`move ${n} to end`, async () => { const m = (await h.api('GET', `moves/${n}`)).body; return m && m.ended ? m : null; }, timeout, 100);
}
async function clickAt(page, u, v) {
  await page.locator('#section').scrollIntoViewIfNeeded();
  const p = await page.evaluate(([a, b]) => window.tripodConsole.section.pagePoint(a, b), [u, v]);
  await page.mouse.click(p.x, p.y);
}
async function targetOnPage(page) { return page.evaluate(() => [document.getElementById('tx').value, document.getElementById('ty').value, document.getElementById('tz').value].map(Number)); }
// Preview, then Go once the page enables it; the move's number
async function previewAndGo(page) {
  const before = await page.evaluate(() => (window.tripodConsole.preview || {}).preview || null);
  await button(page, 'Preview').click();
  await page.waitForFunction((b) => window.tripodConsole.preview && window.tripodConsole.preview.preview !== b && !document.getElementById('go').disabled, before, { timeout: 20000 })
    .catch(async () => { throw new Error(`Go stayed disabled: ${await page.locator('#answer').innerText()} / ${await page.locator('#preview-body').innerText()}`); });
  await button(page, 'Go').click();
  return waitFor('the move to start', async () => ((await status()).move || {}).move, 5000);
}
async function waitSection(page) { await page.waitForFunction(() => !window.tripodConsole.section.state.loading && window.tripodConsole.section.state.curves.length > 0, null, { timeout: 30000 }); }

let A;
try {
  await step('the page connects and shows the DCU\'s state and the measured pose', async () => {
    const res = await fetch(`${h.url}/console/`);
    const csp = res.headers.get('content-security-policy') || '';
    check(/script-src 'self'/.test(csp) && !/unsafe-inline/.test(csp) && /default-src 'none'/.test(csp), `the page's policy forbids inline and remote script: ${csp}`);
    A = await openConsole();
    check(A.external.length === 0, `no request left the station (${A.external.join(', ') || 'none'})`);
    const inline = await A.evaluate(() => [...document.querySelectorAll('script')].filter((s) => !s.src).length);
    check(inline === 0, 'no inline script in the page');
    check(await A.evaluate(() => location.hash === '' && sessionStorage.getItem('tripod.token') !== null && document.cookie === ''),
      'the token left the address bar for the session storage, and no cookie is set');
    await A.waitForFunction(() => document.getElementById('state-word').textContent === 'ready', null, { timeout: 20000 });
    const st = h.tripod(['--json', 'status']);
    check(st.code === 0, `tripod status answers (${st.err.trim()})`);
    const js = JSON.parse(st.out);
    const shown = await A.locator('#status-body tr', { hasText: 'pose' }).innerText();
    const nums = (shown.match(/-?\d+\.\d+/g) || []).map(Number);
    check(nums.length === 3 && ['x', 'y', 'z'].every((k, i) => Math.abs(nums[i] - js.pose[k]) < 5e-4),
      `the page's pose (${nums.join(', ')}) is tripod status's (${js.pose.x.toFixed(4)}, ${js.pose.y.toFixed(4)}, ${js.pose.z.toFixed(4)}) within 0.5 mm`);
    check((await A.locator('#state-word').innerText()).toLowerCase() === js.state.word, `the state word is tripod status's (${js.state.word})`);
    const m3 = await A.evaluate(() => window.tripodConsole.live.gripperOnTable());
    check(['x', 'y', 'z'].every((k, i) => Math.abs(m3[i] - js.pose[k]) < 5e-4), `the 3D gripper (${m3.map((v) => v.toFixed(4)).join(', ')}) is at the measured pose`);
    const source = readdirSync(join(here, '../src/console')).map((f) => readFileSync(join(here, '../src/console', f), 'utf8')).join('\n');
    check(!/innerHTML|outerHTML|insertAdjacentHTML|document\.write/.test(source), 'the console\'s source inserts nothing as HTML');
    await A.screenshot({ path: join(shots, 'console-idle.png') });
  });

  await step('a console commands only once it takes control', async () => {
    await button(A, 'Take control').click();
    await A.waitForFunction(() => /This console holds control/.test(document.getElementById('control-text').textContent), null, { timeout: 5000 });
    check((await status()).control && (await status()).control.client === 'console', 'the station says a console holds control');
    const cli = h.tripod(['move', '--to', '0.1,1.4,0.2', '--yes']);
    check(cli.code === 4 && /holds control/.test(cli.err), `tripod move is refused while a console holds control (${cli.code}: ${cli.err.trim()})`);
  });

  let target;
  await step('a target clicked in a section, previewed, then Go: the move completes and the 3D gripper ends within 1 mm of it', async () => {
    await waitSection(A);
    const before = await status();
    await clickAt(A, 0.12, 1.33);
    target = await targetOnPage(A);
    check(Math.abs(target[0] - 0.12) < 0.01 && Math.abs(target[1] - 1.33) < 0.01 && Math.abs(target[2] - 0.2) < 1e-9, `the click chose (${target.join(', ')})`);
    check(/inside the service area/.test(await A.locator('#section-hint').innerText()), 'the section says the target is inside');
    check(await button(A, 'Go').isDisabled(), 'Go is disabled before a preview');
    await button(A, 'Preview').click();
    await A.waitForFunction(() => /feasible: certified/.test(document.getElementById('preview-body').textContent), null, { timeout: 20000 });
    const text = await A.locator('#preview-body').innerText();
    check(/T\s+\d/.test(text) && /link-sine/.test(text) && /end pose/.test(text) && /end tilt/.test(text) && /peak speed/.test(text) && /peak force/.test(text),
      'the preview shows T, the law, the end pose and tilt, peak speeds and forces against their limits');
    check((await A.evaluate(() => window.tripodConsole.preview.path.length)) > 10, 'the planned path is drawn');
    await A.screenshot({ path: join(shots, 'console-preview.png') });
    check(!(await status()).move && (await status()).moves_completed === before.moves_completed, 'a preview moves nothing');
    await A.waitForFunction(() => !document.getElementById('go').disabled, null, { timeout: 5000 });
    A.evaluate(() => window.tripodConsole.live.resetStats());
    await button(A, 'Go').click();
    const n = await waitFor('the move to start', async () => ((await status()).move || {}).move, 5000);
    await sleep(1200);
    await A.screenshot({ path: join(shots, 'console-moving.png') });
    figures.view = await A.evaluate(() => window.tripodConsole.live.stats());
    const m = await waitMoveEnd(n);
    check(m.outcome === 'completed', `the move completed (${m.outcome})`);
    await sleep(600);  // (settled)
    const g = await A.evaluate(() => window.tripodConsole.live.gripperOnTable());
    const d = Math.hypot(g[0] - target[0], g[1] - target[1], g[2] - target[2]);
    figures.final_mm = d * 1e3;
    check(d < 1e-3, `the 3D view's gripper ends ${(d * 1e3).toFixed(2)} mm from the target`);
    check(await button(A, 'Go').isDisabled(), 'Go is disabled again: the preview ran');
    await A.waitForFunction((k) => [...document.querySelectorAll('#log li')].some((li) => li.textContent.includes(`move ${k} ended, completed`)), n, { timeout: 5000 });
    check(true, 'the log shows the move\'s end');
    const [dl] = await Promise.all([A.waitForEvent('download', { timeout: 60000 }), button(A, `Report of move ${n}`).click()]);
    const file = join(work, `report-${n}.html`);
    await dl.saveAs(file);
    const html = readFileSync(file, 'utf8');
    check(html.length > 10000 && /<html/i.test(html) && html.includes('station'), `the move's report downloads from its link (${html.length} bytes)`);
  });

  await step('Hold and Resume during a move: it completes, with no fault', async () => {
    await A.fill('#tx', '-0.1');
    await A.dispatchEvent('#tx', 'change');
    const n = await previewAndGo(A);
    await waitFor('progress', async () => (((await status()).move || {}).progress || 0) > 0.2, 20000);
    await button(A, 'Hold').click();
    await A.waitForFunction(() => document.getElementById('state-word').textContent === 'held', null, { timeout: 5000 });
    await sleep(500);  // (the clock comes to rest over 0.25 s)
    const p1 = (await status()).move.progress;
    await sleep(800);
    const p2 = (await status()).move.progress;
    check(Math.abs(p2 - p1) < 0.02, `held: the progress stands (${p1.toFixed(3)} → ${p2.toFixed(3)})`);
    await button(A, 'Resume').click();
    const m = await waitMoveEnd(n);
    check(m.outcome === 'completed' && !m.fault, `it completed (${m.outcome}), no fault (${m.fault || 'none'})`);
    // the feed hold's key
    await A.fill('#tx', '0.1');
    await A.dispatchEvent('#tx', 'change');
    const n2 = await previewAndGo(A);
    await waitFor('progress', async () => (((await status()).move || {}).progress || 0) > 0.2, 20000);
    await button(A, 'Preview').focus();  // (Space on a focused button holds, and does not press it)
    const shown = await A.evaluate(() => (window.tripodConsole.preview || {}).preview || null);
    await A.keyboard.press('Space');
    await A.waitForFunction(() => document.getElementById('state-word').textContent === 'held', null, { timeout: 5000 });
    check(true, 'Space holds the move');
    await sleep(300);
    check(await A.evaluate((k) => ((window.tripodConsole.preview || {}).preview || null) === k, shown), 'and does not press the focused button (no new preview)');
    await button(A, 'Resume').click();
    check((await waitMoveEnd(n2)).outcome === 'completed', 'and it completes after Resume');
  });

  await step('an unreachable target clicked: no move, the nearest point offered', async () => {
    const before = await status();
    await clickAt(A, 0.0, 0.35);
    const hintText = await A.locator('#section-hint').innerText();
    check(/outside the service area/.test(hintText), `the section says the target is outside: ${hintText}`);
    await button(A, 'Preview').click();
    await A.waitForFunction(() => !document.getElementById('unreachable').hidden, null, { timeout: 20000 });
    const text = await A.locator('#unreachable-text').innerText();
    const nearest = (text.match(/nearest reachable point is \(([^)]+)\)/) || [])[1];
    check(!!nearest, `the nearest point is offered: ${text}`);
    check(await button(A, 'Use the nearest point').isVisible(), 'with a button to take it');
    check(await button(A, 'Go').isDisabled(), 'Go stays disabled');
    await sleep(300);
    const after = await status();
    check(!after.move && after.moves_completed === before.moves_completed && after.last_move.move === before.last_move.move, 'no move started');
    await button(A, 'Use the nearest point').click();
    await A.waitForFunction(() => window.tripodConsole.preview && window.tripodConsole.preview.feasible !== undefined, null, { timeout: 20000 });
    const t = await targetOnPage(A), nn = nearest.split(',').map(Number);
    check(t.every((v, i) => Math.abs(v - nn[i]) < 1e-3), `the nearest point became the target (${t.join(', ')}), previewed, not run`);
    check(!(await status()).move, 'and nothing moved');
  });

  await step('a second page watches the same move; its Go is refused until it takes control; its E-stop works', async () => {
    const B = await openConsole({ width: 1024, height: 768 });
    check(/holds control/.test(await B.locator('#control-text').innerText()), `the second page watches: ${await B.locator('#control-text').innerText()}`);
    for (const [id, v] of [['#tx', '0.15'], ['#ty', '1.35'], ['#tz', '0.2']]) {
      await A.fill(id, v);
      await A.dispatchEvent(id, 'change');
    }
    await A.fill('#duration', '12');  // (a slow move: time to watch it)
    const n = await previewAndGo(A);
    await A.fill('#duration', 'auto');
    await B.waitForFunction(() => document.getElementById('state-word').textContent === 'moving', null, { timeout: 5000 });
    check(true, 'the second page sees the move');
    // its own preview (a re-target of the running move), and Go: refused
    await B.fill('#tx', '0.05');
    await B.dispatchEvent('#tx', 'change');
    await button(B, 'Preview').click();
    await B.waitForFunction(() => !document.getElementById('go').disabled, null, { timeout: 20000 });
    await button(B, 'Go').click();
    await B.waitForFunction(() => /refused/.test(document.getElementById('answer').textContent), null, { timeout: 5000 });
    check(/holds control/.test(await B.locator('#answer').innerText()), `the watcher's Go is refused: ${await B.locator('#answer').innerText()}`);
    check(((await status()).move || {}).move === n && !((await status()).move.retargets || []).length, 'the move runs on as it was');
    // the watcher's E-stop
    await B.evaluate(() => window.tripodConsole.live.resetStats());
    await button(B, 'E-stop').click();
    const e = await B.waitForFunction(() => window.tripodConsole.estopClick && window.tripodConsole.estopClick.dcu_s, null, { timeout: 5000 }).then((x) => x.jsonValue());
    figures.estop_dcu_s = e;
    check(e <= 0.1, `the DCU reported its E-stop ${(e * 1e3).toFixed(0)} ms of its time after the click`);
    const m = await waitMoveEnd(n);
    check(m.outcome === 'estop', `the move ended estop (${m.outcome})`);
    await A.waitForFunction(() => document.getElementById('state-word').textContent === 'estop', null, { timeout: 5000 });
    await A.screenshot({ path: join(shots, 'console-fault.png') });
    check(/clear/i.test(await A.locator('#state-way').innerText()), `the way out is named: ${await A.locator('#state-way').innerText()}`);
    // Clear from the watcher is refused; it takes control, clears, and its Go works
    await button(B, 'Clear').click();
    await B.waitForFunction(() => /clear refused/.test(document.getElementById('answer').textContent), null, { timeout: 5000 });
    check(true, 'the watcher\'s Clear is refused');
    await button(B, 'Take control').click();
    await B.waitForFunction(() => /This console holds control/.test(document.getElementById('control-text').textContent), null, { timeout: 5000 });
    await A.waitForFunction(() => /Watching/.test(document.getElementById('control-text').textContent), null, { timeout: 5000 });
    check(true, 'the second page took control; the first now watches');
    await button(B, 'Clear').click();
    await B.waitForFunction(() => document.getElementById('state-word').textContent === 'ready', null, { timeout: 5000 });
    await B.fill('#duration', '10');
    const n2 = await previewAndGo(B);
    check(n2 > n, `its Go runs move ${n2}`);
    // the first page, watching, may still hold it
    await button(A, 'Hold').click();
    await B.waitForFunction(() => document.getElementById('state-word').textContent === 'held', null, { timeout: 5000 });
    check(true, 'the watcher\'s Hold holds it');
    await button(B, 'Resume').click();
    check((await waitMoveEnd(n2)).outcome === 'completed', 'and it completes');
    await B.close();
    await A.waitForFunction(() => /No console holds control/.test(document.getElementById('control-text').textContent), null, { timeout: 5000 });
    check(true, 'a closed page\'s control is let go');
  });

  await step('a jog held down, then the tab closed: the rod at rest within 200 ms of the DCU\'s time', async () => {
    const J = await openConsole();
    await button(J, 'Take control').click();
    await J.waitForFunction(() => /This console holds control/.test(document.getElementById('control-text').textContent), null, { timeout: 5000 });
    await button(J, 'rod 1 −').scrollIntoViewIfNeeded();
    const b = await button(J, 'rod 1 −').boundingBox();
    await J.mouse.move(b.x + b.width / 2, b.y + b.height / 2);
    await J.mouse.down();
    const jog = await waitFor('the jog', async () => (await status()).jog, 5000).catch(async (e) => { throw new Error(`${e.message}: ${await J.locator('#answer').innerText()} / ${JSON.stringify((await status()).state)}`); });
    await sleep(800);
    check(((await status()).jog || {}).travelled > 0.002, `the rod moves while held (${(((await status()).jog || {}).travelled * 1e3).toFixed(1)} mm)`);
    await J.context().close();
    const rec = await waitFor('the jog to end', async () => { const m = (await h.api('GET', `moves/${jog.jog}`)).body; return m && m.ended ? m : null; }, 10000);
    figures.jog_rest_s = rec.rest_after_last_renewal_s;
    check(rec.rest_after_last_renewal_s !== null && rec.rest_after_last_renewal_s <= 0.2,
      `at rest ${(rec.rest_after_last_renewal_s * 1e3).toFixed(0)} ms of the DCU's time after the last confirmation before the tab closed (${rec.outcome})`);
  });

  await step('a jog by touch: it runs while the finger is down and stops when lifted', async () => {
    const T = await openConsole({ width: 1024, height: 768 }, { hasTouch: true, isMobile: false });
    await button(T, 'Take control').click();
    await T.waitForFunction(() => /This console holds control/.test(document.getElementById('control-text').textContent), null, { timeout: 5000 });
    await button(T, 'z +').scrollIntoViewIfNeeded();
    const b = await button(T, 'z +').boundingBox();
    const cdp = await T.context().newCDPSession(T);
    const pt = [{ x: b.x + b.width / 2, y: b.y + b.height / 2 }];
    await cdp.send('Input.dispatchTouchEvent', { type: 'touchStart', touchPoints: pt });
    const jog = await waitFor('the jog', async () => (await status()).jog, 5000).catch(async (e) => { throw new Error(`${e.message}: ${await T.locator('#answer').innerText()}`); });
    await sleep(700);
    const mid = (await status()).jog;
    await cdp.send('Input.dispatchTouchEvent', { type: 'touchEnd', touchPoints: [] });
    const rec = await waitFor('the jog to end', async () => { const m = (await h.api('GET', `moves/${jog.jog}`)).body; return m && m.ended ? m : null; }, 10000);
    check(mid && mid.travelled > 0.002 && rec.outcome === 'released', `the touch jog ran ${mid ? (mid.travelled * 1e3).toFixed(1) : '?'} mm and was let go (${rec.outcome})`);
    // both sizes: the commands in view, E-stop among them
    for (const [w, hh] of [[1024, 768], [1280, 800]]) {
      await T.setViewportSize({ width: w, height: hh });
      await sleep(200);
      const boxes = [];
      for (const name of ['Go', 'Hold', 'Resume', 'Stop', 'Clear', 'E-stop']) boxes.push([name, await button(T, name).boundingBox()]);
      const inView = boxes.every(([, x]) => x && x.x >= 0 && x.y >= 0 && x.x + x.width <= w && x.y + x.height <= hh);
      const apart = boxes.every(([, p], i) => boxes.every(([, q], j) => i === j || p.x + p.width <= q.x || q.x + q.width <= p.x || p.y + p.height <= q.y || q.y + q.height <= p.y));
      check(inView && apart, `at ${w}×${hh} the six commands are in view and apart`);
      await T.locator('#right').evaluate((e) => e.scrollTo(0, e.scrollHeight));
      const eb = await button(T, 'E-stop').boundingBox();
      check(eb && eb.y >= 0 && eb.y + eb.height <= hh && !(await button(T, 'E-stop').isDisabled()), `at ${w}×${hh}, scrolled, E-stop stays in view and enabled`);
    }
    await T.context().close();
  });

  await step('taught points: teach the pose, preview a point, run a program', async () => {
    await A.reload();
    await A.waitForFunction(() => window.tripodConsole && window.tripodConsole.ready, null, { timeout: 60000 });
    await button(A, 'Take control').click();
    await A.waitForFunction(() => /This console holds control/.test(document.getElementById('control-text').textContent), null, { timeout: 5000 });
    check(await A.evaluate(() => sessionStorage.getItem('tripod.token') !== null), 'a reload keeps the token (session storage)');
    await A.fill('#teach-name', 'here');
    await button(A, 'Teach the current pose').click();
    await A.waitForSelector('text=Preview here', { timeout: 5000 });
    const pts = (await h.api('GET', 'points')).body.points;
    check(pts.some((p) => p.name === 'here'), 'the station has the point');
    // move away, then a program back to it
    await A.fill('#tx', '0.2');
    await A.dispatchEvent('#tx', 'change');
    const n = await previewAndGo(A);
    await waitMoveEnd(n);
    await A.waitForFunction(() => document.getElementById('state-word').textContent === 'ready', null, { timeout: 5000 });
    await button(A, 'Preview here').click();
    await A.waitForFunction(() => window.tripodConsole.preview && window.tripodConsole.preview.kind === 'point', null, { timeout: 20000 });
    check(await A.evaluate(() => window.tripodConsole.preview.feasible), 'the point\'s preview is feasible');
    await A.getByRole('checkbox', { name: 'run here in the program' }).check();
    await button(A, 'Run the ticked points as a program').click();
    const prog = await waitFor('the program to end', async () => { const p = (await h.api('GET', 'program')).body; return p && p.ended ? p : null; }, 60000, 200);
    check(prog.outcome === 'completed', `the program completed (${prog.outcome})`);
    const here = pts.find((p) => p.name === 'here');
    const l = (await status()).lengths;
    check(l.every((v, i) => Math.abs(v - here.lengths[i]) < 1.5e-3), 'and the rods are back at the taught lengths');
  });

  await step('Esc is the E-stop; a page without the token asks for it', async () => {
    await A.locator('#view').click();
    await A.keyboard.press('Escape');
    await A.waitForFunction(() => document.getElementById('state-word').textContent === 'estop', null, { timeout: 5000 });
    check(((await status()).status_words || '').includes('estop'), 'Esc put the DCU in its E-stop');
    await button(A, 'Clear').click();
    await A.waitForFunction(() => document.getElementById('state-word').textContent === 'ready', null, { timeout: 5000 });
    const ctx = await browser.newContext();
    const P = await ctx.newPage();
    await P.goto(h.consoleUrl.replace(/#.*/, ''));
    await P.getByRole('button', { name: 'Connect', exact: true }).waitFor({ timeout: 10000 });
    check(await P.evaluate(() => window.tripodConsole.robot === null), 'without the token the page asks for it, and has nothing of the machine');
    await P.getByLabel('token', { exact: true }).fill(h.token);
    await P.getByRole('button', { name: 'Connect', exact: true }).click();
    await P.waitForFunction(() => window.tripodConsole && window.tripodConsole.ready, null, { timeout: 60000 });
    check(true, 'with it typed in, the page connects');
    await ctx.close();
  });

  await step('the screenshots are drawn', async () => {
    for (const f of ['console-idle.png', 'console-preview.png', 'console-moving.png', 'console-fault.png']) {
      const s = pixelStats(decodePng(readFileSync(join(shots, f))));
      check(s.distinct > 200 && s.drawn > 0.3, `${f}: ${s.distinct} colours, ${(s.drawn * 100).toFixed(0)} % drawn`);
    }
  });
  check(pageErrors.length === 0, `no error in the pages (${pageErrors.join('; ') || 'none'})`);
} finally {
  await browser.close();
  await h.stop();
}

const v = figures.view || {};
console.log('\nfigures (this machine, Chromium with its software renderer):');
console.log(`  3D view during a move: ${v.fps} frames/s; a shown sample's age at its frame, from its arrival: p50 ${(v.p50 || NaN).toFixed(1)} ms, p95 ${(v.p95 || NaN).toFixed(1)} ms, max ${(v.max || NaN).toFixed(1)} ms over ${v.n} frames`);
if (v.station) console.log(`  from the station's sending it: p50 ${v.station.p50.toFixed(1)} ms, p95 ${v.station.p95.toFixed(1)} ms, max ${v.station.max.toFixed(1)} ms`);
console.log(`  final distance of the 3D gripper to the target: ${(figures.final_mm || NaN).toFixed(2)} mm`);
console.log(`  E-stop: the DCU's first sample in its E-stop ${((figures.estop_dcu_s || NaN) * 1e3).toFixed(0)} ms of its time after the click`);
console.log(`  jog, tab closed: at rest ${((figures.jog_rest_s || NaN) * 1e3).toFixed(0)} ms of the DCU's time after its last confirmation`);
writeFileSync(join(work, 'figures.json'), JSON.stringify(figures, null, 1));
if (failures.length) {
  console.log(`\n${failures.length} failed:\n${failures.join('\n')}`);
  console.log(h.stderr().slice(-2000));
  process.exit(1);
}
console.log('\nall passed');
