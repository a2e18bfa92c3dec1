// tripod station on tripod dcu-sim, as processes in a folder of their own, for the console's browser
// test and the README's screenshots: a key, the simulated DCU on 127.0.0.1, the station with its own
// runtime folder, log and points, and the console's URL (with its token) from what the station prints.
import { spawn, spawnSync } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, rmSync } from 'node:fs';
import { join } from 'node:path';

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

export async function waitFor(what, fn, timeoutMs = 20000, everyMs = 50) {
  const end = Date.now() + timeoutMs;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) throw new Error(`timed out waiting for ${what}`);
    await sleep(everyMs);
  }
}

// realtime: the station under SCHED_FIFO (tripod station --realtime), as beside a robot: with both
// processors busy a station of ordinary priority misses 100 ms at times (measured: 0.10 to 0.18 s with
// six busy processes), which trips the DCU's watchdog.
// watchdog: the DCU's, in its time. The browser test gives it 0.5 s: on this project's 2-core VM, while
// Chromium draws the console with its software renderer, the whole machine stands still for about
// 100 ms now and then (a probe under SCHED_FIFO 50 saw the same 100 ms gaps as the station's loop), and
// the real 0.1 s would trip. The watchdog itself is tested in station_test and control_test.
export async function startStation(tripod, dir, { speed = 1, simArgs = [], realtime = process.getuid && process.getuid() === 0 ? 20 : 0, watchdog = 0.5 } = {}) {
  rmSync(dir, { recursive: true, force: true });
  mkdirSync(join(dir, 'run'), { recursive: true });
  const env = { ...process.env, XDG_RUNTIME_DIR: join(dir, 'run') };
  const key = join(dir, 'dcu.key');
  const kg = spawnSync(tripod, ['keygen', '--out', key], { env });
  if (kg.status !== 0) throw new Error(`keygen: ${kg.stderr}`);
  const procs = [];
  const simReady = join(dir, 'sim.ready');
  const sim = spawn(tripod, ['dcu-sim', '--key', key, '--listen', 'udp://127.0.0.1:0', '--speed', String(speed), '--ready', simReady,
    '--exit-after', '1800', ...(watchdog ? ['--watchdog', String(watchdog)] : []), ...simArgs], { env, stdio: ['ignore', 'ignore', 'pipe'] });
  procs.push(sim);
  // (whatever becomes of this script, its processes end with it)
  process.on('exit', () => { for (const p of procs) if (p.exitCode === null) p.kill('SIGKILL'); });
  let simErr = '';
  sim.stderr.on('data', (d) => (simErr += d));
  const dcu = (await waitFor('dcu-sim', () => existsSync(simReady) && readFileSync(simReady, 'utf8').trim())).trim();
  const stReady = join(dir, 'station.ready');
  const st = spawn(tripod, ['station', '--dcu', dcu, '--key', key, '--listen', 'http://127.0.0.1:0', '--log', dir, '--points', join(dir, 'points.yaml'),
    '--ready', stReady, '--exit-after', '1800', ...(realtime ? ['--realtime', String(realtime)] : [])], { env, stdio: ['ignore', 'pipe', 'pipe'] });
  procs.push(st);
  let out = '', err = '';
  st.stdout.on('data', (d) => (out += d));
  st.stderr.on('data', (d) => (err += d));
  const url = (await waitFor('the station', () => existsSync(stReady) && readFileSync(stReady, 'utf8').trim(), 30000)).trim();
  const consoleUrl = await waitFor('the console URL', () => (/console: (\S+)/.exec(out) || [])[1], 5000);
  const token = readFileSync(join(dir, 'run/tripod/station.token'), 'utf8').trim();
  const h = {
    dir, env, dcu, url, consoleUrl, token, sim, station: st,
    stderr: () => `station: ${err}\ndcu-sim: ${simErr}`,
    // the station's API, as a script would ask it (no Origin: not a browser)
    async api(method, path, body) {
      const r = await fetch(`${url}/api/v1/${path}`, {
        method, headers: { Authorization: `Bearer ${token}`, 'Content-Type': 'application/json', 'X-Tripod-Client': 'test' },
        body: body === undefined ? undefined : JSON.stringify(body),
      });
      return { status: r.status, body: await r.json().catch(() => null) };
    },
    // a tripod command against this station (its runtime folder)
    tripod(args) {
      const r = spawnSync(tripod, args, { env, encoding: 'utf8', timeout: 60000 });
      return { code: r.status, out: r.stdout, err: r.stderr };
    },
    async stop() {
      for (const p of procs.reverse()) {
        if (p.exitCode === null) p.kill('SIGTERM');
        await Promise.race([new Promise((r) => p.once('exit', r)), sleep(8000)]);
        if (p.exitCode === null) p.kill('SIGKILL');
      }
    },
  };
  return h;
}
