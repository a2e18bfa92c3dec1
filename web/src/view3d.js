// The tripod in 3D (three.js): turntable, tilting base, the four links as actuators (housing and rod),
// the hinges, the gripper, and the translucent service area, animated along the selected move.
// Frame O of the model: x along the tilt axis, y forward, z up; the base turns by phi about x.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { lawLine } from './style.js';

const ROD = 0x9aa3ad, HINGE = 0x30343b, BASE = 0x6b7785, TABLE = 0xb9c0c8;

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

// a cylinder of unit height along y, placed between two points
function segment(radius, colour) {
  const m = new THREE.Mesh(new THREE.CylinderGeometry(radius, radius, 1, 20), new THREE.MeshStandardMaterial({ color: colour, roughness: 0.55, metalness: 0.2 }));
  return m;
}
const Y = new THREE.Vector3(0, 1, 0);
function place(mesh, a, b) {
  const d = new THREE.Vector3().subVectors(b, a);
  const len = d.length();
  mesh.position.copy(a).addScaledVector(d, 0.5);
  mesh.scale.set(1, Math.max(len, 1e-6), 1);
  if (len > 0) mesh.quaternion.setFromUnitVectors(Y, d.multiplyScalar(1 / len));
}

// force ratio 0..1 to a colour: grey-green at rest, through amber, to red at the limit
function forceColour(ratio) {
  const r = Math.min(1, Math.max(0, ratio));
  const c0 = new THREE.Color(0x5b8c5a), c1 = new THREE.Color(0xe0a030), c2 = new THREE.Color(0xd62728);
  return r < 0.5 ? c0.lerp(c1, r / 0.5) : c1.lerp(c2, (r - 0.5) / 0.5);
}

export function createView3d(box, D, moves) {
  const g = D.robot.geometry, fmax = D.robot.actuator.force_max;
  const lmin = D.robot.links.map((l) => l.min);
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
  for (const [name, c] of [['link housing: force 0', '#5b8c5a'], ['half the limit', '#e0a030'], ['at the limit', '#d62728'], ['rod', '#9aa3ad'], ['service area', 'rgba(74,144,217,0.5)'], ['frame O: x', '#ff0000'], ['y', '#00ff00'], ['z', '#0000ff']]) {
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
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(3, -2, 5);
  scene.add(sun);

  // the turntable carries everything: frame O is fixed to it
  const R = Math.max(g.OB, g.OK) + 0.25, zt = -g.DK - 0.14;
  const table = new THREE.Group();
  scene.add(table);
  const disk = new THREE.Mesh(new THREE.CylinderGeometry(R, R, 0.06, 64), new THREE.MeshStandardMaterial({ color: TABLE, roughness: 0.8 }));
  disk.rotation.x = Math.PI / 2;
  disk.position.z = zt - 0.03;
  table.add(disk);
  const grid = new THREE.GridHelper(6, 30, 0xc5ccd5, 0xdde2e8);
  grid.rotation.x = Math.PI / 2;
  grid.position.z = zt - 0.061;
  scene.add(grid);
  const V = (x, y, z) => new THREE.Vector3(x, y, z);
  const B = V(g.OB, 0, 0), C = V(-g.OB, 0, 0), Dp = V(0, -g.OK, -g.DK);
  // posts that hold the tilt axis, and the bracket of link 4's fixed hinge D
  for (const x of [g.OB + 0.07, -g.OB - 0.07]) {
    const post = segment(0.03, BASE);
    place(post, V(x, 0, zt), V(x, 0, 0));
    table.add(post);
  }
  const bracket = segment(0.025, BASE);
  place(bracket, V(0, -g.OK, zt), Dp);
  table.add(bracket);
  const axle = segment(0.022, HINGE);
  place(axle, V(-g.OB - 0.07, 0, 0), V(g.OB + 0.07, 0, 0));
  table.add(axle);
  // the tilting base: the lever O -> A and a plate along the axis, turned by phi about x
  const base = new THREE.Group();
  table.add(base);
  const lever = new THREE.Mesh(new THREE.BoxGeometry(0.09, 0.05, g.OA), new THREE.MeshStandardMaterial({ color: BASE, roughness: 0.6 }));
  lever.position.z = g.OA / 2;
  base.add(lever);
  const plate = new THREE.Mesh(new THREE.BoxGeometry(2 * g.OB + 0.1, 0.16, 0.035), new THREE.MeshStandardMaterial({ color: BASE, roughness: 0.6 }));
  base.add(plate);
  // hinges
  const hingeMat = new THREE.MeshStandardMaterial({ color: HINGE, roughness: 0.4, metalness: 0.4 });
  const ball = (r) => new THREE.Mesh(new THREE.SphereGeometry(r, 24, 16), hingeMat);
  const hA = ball(0.04), hB = ball(0.04), hC = ball(0.04), hD = ball(0.04), hM = ball(0.035);
  hB.position.copy(B), hC.position.copy(C), hD.position.copy(Dp);
  table.add(hA, hB, hC, hD, hM);
  // the links: a housing from the fixed end and the rod out of it
  const links = [0, 1, 2, 3].map(() => {
    const housing = segment(0.032, 0x5b8c5a), rod = segment(0.016, ROD);
    table.add(housing, rod);
    return { housing, rod };
  });
  // the gripper at M: a wrist and two fingers
  const gripper = new THREE.Group();
  const gm = new THREE.MeshStandardMaterial({ color: 0x222831, roughness: 0.5 });
  const wrist = new THREE.Mesh(new THREE.BoxGeometry(0.1, 0.06, 0.05), gm);
  wrist.position.z = -0.05;
  gripper.add(wrist);
  for (const x of [-0.035, 0.035]) {
    const f = new THREE.Mesh(new THREE.BoxGeometry(0.015, 0.03, 0.1), gm);
    f.position.set(x, 0, -0.12);
    gripper.add(f);
  }
  table.add(gripper);

  // the frame O: x red, y green, z blue
  const axes = new THREE.AxesHelper(0.4);
  axes.renderOrder = 3;
  table.add(axes);

  // the service area
  let bounds = new THREE.Box3(V(-1, 0, -1), V(1, 1.5, 1.5));
  if (D.mesh.f.length) {
    const geo = new THREE.BufferGeometry();
    geo.setAttribute('position', new THREE.Float32BufferAttribute(D.mesh.v, 3));
    geo.setIndex(D.mesh.f);
    geo.computeVertexNormals();
    const area = new THREE.Mesh(geo, new THREE.MeshLambertMaterial({ color: 0x4a90d9, transparent: true, opacity: 0.13, depthWrite: false, side: THREE.DoubleSide }));
    area.renderOrder = 2;
    table.add(area);
    geo.computeBoundingBox();
    bounds = geo.boundingBox.clone();
  }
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

  function pose(s) {
    const phi = s.phi, M = V(s.p[0], s.p[1], s.p[2]);
    const A = V(0, -g.OA * Math.sin(phi), g.OA * Math.cos(phi));
    base.rotation.x = phi;
    table.rotation.z = s.yaw || 0;
    hA.position.copy(A);
    hM.position.copy(M);
    gripper.position.copy(M);
    const ends = [[A, M], [B, M], [C, M], [Dp, A]];
    ends.forEach(([a, b], i) => {
      const d = new THREE.Vector3().subVectors(b, a).normalize();
      const h = 0.55 * lmin[i];
      const hEnd = a.clone().addScaledVector(d, h);
      place(links[i].housing, a, hEnd);
      place(links[i].rod, a.clone().addScaledVector(d, 0.9 * h), b);
      const F = s.F[i];
      links[i].housing.material.color.copy(F === null ? new THREE.Color(0x999999) : forceColour(Math.abs(F) / fmax));
    });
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
      yaw: table.rotation.z, gripperWorld: (() => {
        table.updateMatrixWorld(true);
        const w = gripper.getWorldPosition(new THREE.Vector3());
        return [w.x, w.y, w.z];
      })(),
    }),
    canvas: renderer.domElement,
  };
}
