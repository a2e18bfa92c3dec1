// The tripod in 3D (three.js): turntable, tilting base, the four links as actuators (housing and rod),
// the hinges, the gripper, and the translucent service area, animated along the selected move.
// Frame O of the model: x along the tilt axis, y forward, z up; the base turns by phi about x.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { lawLine } from './style.js';
import { addLights, addMachine, addServiceArea, FORCE_LEGEND, V } from './machine3d.js';


// the sample at time t of a move, linearly between its samples
export function sampleAt(law, t) {
  const ts = law.t, n = ts.length;
  if (t <= ts[0]) return pick(law, 0, 0, 0);
  if (t >= ts[n - 1]) return pick(law, n - 1, n - 1, 0);
  let a = 0, b = n - 1;
  while (b - a > 1) {
    const m = (a + b) >> 1;
    if (ts[m] <= t) a = m; else b = m;
  }
  return pick(law, a, b, (t - ts[a]) / (ts[b] - ts[a]));
}

function pick(law, a, b, w) {
  const lerp = (arr) => (arr[a] === null || arr[b] === null ? null : arr[a] + (arr[b] - arr[a]) * w);
  return {
    l: law.l.map(lerp), p: law.p.map(lerp), phi: lerp(law.phi), F: law.F.map(lerp), dl: law.dl.map(lerp),
    yaw: law.yaw ? lerp(law.yaw) : 0,  // the turntable, where the run recorded it
  };
}

function el(tag, attrs = {}, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

export function createView3d(box, D, moves) {
  const fmax = D.robot.actuator.force_max;
  const canvasHolder = el('div', { class: 'canvas-holder' });
  canvasHolder.append(el('div', { class: 'view-title' }, 'The tripod in 3D: turntable, tilting base, links 1–4, gripper M, service area [m]'));
  box.append(canvasHolder);
  const controls = el('div', { class: 'controls' });
  const lawSel = el('select', { id: 'law-select', 'aria-label': 'move' });
  moves.forEach((m, i) => lawSel.append(el('option', { value: String(i) }, m.name)));
  const playBtn = el('button', { id: 'play', type: 'button' }, 'Play');
  const slider = el('input', { id: 'time-slider', type: 'range', min: '0', max: '1000', step: '1', value: '0', 'aria-label': 'time' });
  const speedSel = el('select', { id: 'speed', 'aria-label': 'playback speed' });
  for (const s of [0.5, 1, 2, 4]) speedSel.append(el('option', { value: String(s) }, `${s}×`));
  speedSel.value = '1';
  const timeLabel = el('span', { id: 'time-label' }, 't = 0.000 s');
  controls.append(el('label', {}, 'move '), lawSel, playBtn, slider, timeLabel, speedSel);
  box.append(controls);
  const legend = el('div', { class: 'legend3d' });
  for (const [name, c] of [...FORCE_LEGEND, ['service area', 'rgba(74,144,217,0.5)'], ['frame O: x', '#ff0000'], ['y', '#00ff00'], ['z', '#0000ff']]) {
    const s = el('span', { style: `--c: ${c}` }, name);
    legend.append(s);
  }
  box.append(legend);
  const readout = el('div', { class: 'readout', id: 'readout' });
  box.append(readout);
  if (!moves.length) {
    lawSel.disabled = playBtn.disabled = slider.disabled = true;
    readout.textContent = 'No move in this run: the robot is not drawn.';
  }

  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
  renderer.setClearColor(0xf3f5f8);
  canvasHolder.append(renderer.domElement);
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(38, 2, 0.01, 100);
  camera.up.set(0, 0, 1);
  addLights(scene);

  const mach = addMachine(scene, D.robot);
  const { table, gripper, hA, ball, Dp, zt, pose } = mach;
  // the service area
  const bounds = addServiceArea(table, D.mesh);
  bounds.expandByPoint(Dp).expandByPoint(V(0, 0, zt));
  const centre = bounds.getCenter(new THREE.Vector3());
  const size = bounds.getSize(new THREE.Vector3()).length();
  camera.position.set(centre.x + 0.72 * size, centre.y - 0.62 * size, centre.z + 0.36 * size);
  const orbit = new OrbitControls(camera, renderer.domElement);
  orbit.target.copy(centre);
  orbit.update();

  // the path of the selected move
  let pathLine = null;
  const endMarks = [ball(0.02), ball(0.02)];
  table.add(...endMarks);

  const st = { law: 0, t: 0, playing: false, speed: 1, frames: 0, sample: null };
  let dirty = true, last = performance.now();
  const T = () => {
    const m = moves[st.law];
    return m.t[m.t.length - 1];
  };

  function setLaw(i) {
    if (!moves.length) return;
    st.law = Math.max(0, Math.min(moves.length - 1, i));
    lawSel.value = String(st.law);
    const m = moves[st.law];
    if (pathLine) {
      table.remove(pathLine);
      pathLine.geometry.dispose();
    }
    const pts = [];
    for (let k = 0; k < m.t.length; ++k) pts.push(m.p[0][k], m.p[1][k], m.p[2][k]);
    const geo = new THREE.BufferGeometry();
    geo.setAttribute('position', new THREE.Float32BufferAttribute(pts, 3));
    pathLine = new THREE.Line(geo, new THREE.LineBasicMaterial({ color: lawLine(m.name, st.law).color }));
    table.add(pathLine);
    const e = m.t.length - 1;
    endMarks[0].position.set(m.p[0][0], m.p[1][0], m.p[2][0]);
    endMarks[1].position.set(m.p[0][e], m.p[1][e], m.p[2][e]);
    setTime(Math.min(st.t, T()));
  }

  function describe(s) {
    const f = (v, d) => (v === null ? '—' : v.toFixed(d));
    const m = moves[st.law];
    return `${m.name}   t = ${st.t.toFixed(3)} s of ${T().toFixed(3)} s\n` +
      `lengths  l = (${s.l.map((v) => f(v, 4)).join(', ')}) m\n` +
      `rates   dl = (${s.dl.map((v) => f(v, 4)).join(', ')}) m/s\n` +
      `gripper  M = (${s.p.map((v) => f(v, 4)).join(', ')}) m   tilt phi = ${f(s.phi, 4)} rad\n` +
      `forces   F = (${s.F.map((v) => f(v, 0)).join(', ')}) N   (limit ${fmax} N)` +
      (m.yaw ? `\nturntable yaw = ${f(s.yaw, 4)} rad` : '');
  }

  function setTime(t) {
    if (!moves.length) return;
    st.t = Math.max(0, Math.min(T(), t));
    st.sample = sampleAt(moves[st.law], st.t);
    pose(st.sample);
    slider.value = String(Math.round((st.t / T()) * 1000));
    timeLabel.textContent = `t = ${st.t.toFixed(3)} s`;
    readout.textContent = describe(st.sample);
    dirty = true;
  }

  function play() {
    if (!moves.length) return;
    if (st.t >= T()) setTime(0);
    st.playing = true;
    playBtn.textContent = 'Pause';
    last = performance.now();
  }
  function pause() {
    st.playing = false;
    playBtn.textContent = 'Play';
  }

  lawSel.addEventListener('change', () => setLaw(Number(lawSel.value)));
  playBtn.addEventListener('click', () => (st.playing ? pause() : play()));
  slider.addEventListener('input', () => {
    pause();
    setTime((Number(slider.value) / 1000) * T());
  });
  speedSel.addEventListener('change', () => (st.speed = Number(speedSel.value)));
  orbit.addEventListener('change', () => (dirty = true));

  function resize() {
    const w = Math.max(320, canvasHolder.clientWidth || box.clientWidth || 800), h = 560;
    renderer.setSize(w, h, false);
    renderer.domElement.style.width = '100%';
    renderer.domElement.style.height = `${h}px`;
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    dirty = true;
  }
  window.addEventListener('resize', resize);
  resize();

  function frame(now) {
    if (st.playing) {
      const dt = Math.min(0.1, (now - last) / 1000);
      let t = st.t + dt * st.speed;
      if (t >= T()) {
        t = T();
        pause();
      }
      setTime(t);
    }
    last = now;
    if (dirty) {
      renderer.render(scene, camera);
      st.frames += 1;
      dirty = false;
    }
    requestAnimationFrame(frame);
  }
  if (moves.length) setLaw(0);
  renderer.render(scene, camera);
  requestAnimationFrame(frame);

  return {
    setLaw, setTime, play, pause,
    state: () => ({
      law: moves.length ? moves[st.law].name : null, t: st.t, T: moves.length ? T() : 0, playing: st.playing, frames: st.frames,
      M: st.sample ? st.sample.p : null, phi: st.sample ? st.sample.phi : null, l: st.sample ? st.sample.l : null,
      A: [hA.position.x, hA.position.y, hA.position.z], gripper: [gripper.position.x, gripper.position.y, gripper.position.z],
      yaw: table.rotation.z, gripperWorld: mach.gripperWorld(),
    }),
    canvas: renderer.domElement,
  };
}
