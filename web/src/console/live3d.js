// The machine live in 3D: as the telemetry measures it (its links' lengths through forward
// kinematics, the turntable, the links' forces against their limit as the station estimates them), the
// service area, the previewed path and the path driven so far. Draws on the browser's frames, only
// when a new sample came (or the view was turned), and measures itself: the frames drawn per second and
// the time from a sample's arrival to the end of the frame that draws it (performance marks).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { addLights, addMachine, addServiceArea, V } from '../machine3d.js';

export function createLive3d(holder, robot) {
  // (no antialiasing, one pixel a pixel, Lambert's shading, a one-sided service area: 30 frames/s and more
  // on a software renderer, measured)
  const renderer = new THREE.WebGLRenderer({ antialias: false });
  // the resolution falls (to half at most) while the view draws fewer than 40 frames/s: on a slow
  // renderer a sample's time to the screen is mostly the frame's
  let resolution = Math.min(1, window.devicePixelRatio || 1);
  renderer.setPixelRatio(resolution);
  renderer.setClearColor(0xf3f5f8);
  holder.append(renderer.domElement);
  const fpsLabel = document.createElement('div');
  fpsLabel.id = 'fps';
  holder.append(fpsLabel);
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(38, 2, 0.01, 100);
  camera.up.set(0, 0, 1);
  addLights(scene);
  const mach = addMachine(scene, robot, { lite: true });
  const { table, ball, Dp, zt } = mach;
  let bounds = new THREE.Box3(V(-1.1, 0, -1.2), V(1.1, 1.7, 1.7));
  bounds.expandByPoint(Dp).expandByPoint(V(0, 0, zt));
  const orbit = new OrbitControls(camera, renderer.domElement);
  function frameView() {
    const centre = bounds.getCenter(new THREE.Vector3()), size = bounds.getSize(new THREE.Vector3()).length();
    camera.position.set(centre.x + 0.72 * size, centre.y - 0.62 * size, centre.z + 0.36 * size);
    orbit.target.copy(centre);
    orbit.update();
  }
  frameView();
  let dirty = true;
  orbit.addEventListener('change', () => (dirty = true));

  // the previewed path (orange), the path driven in this move (blue), the target (a ring)
  const planned = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0xe07b00 }));
  const N = 6000;
  const trailPos = new Float32Array(3 * N);
  const trailGeo = new THREE.BufferGeometry();
  trailGeo.setAttribute('position', new THREE.BufferAttribute(trailPos, 3));
  trailGeo.setDrawRange(0, 0);
  const trail = new THREE.Line(trailGeo, new THREE.LineBasicMaterial({ color: 0x1f6fd1 }));
  const target = ball(0.025);
  target.material = new THREE.MeshLambertMaterial({ color: 0xe07b00 });
  target.visible = false;
  table.add(planned, trail, target);
  let trailN = 0;

  const st = { sample: null, drawn: null, arrived: 0, frames: 0, samples: 0, latencies: [], fromStation: [], frameTimes: [] };

  function setArea(mesh) {
    bounds = addServiceArea(table, mesh, { doubleSided: false });
    bounds.expandByPoint(Dp).expandByPoint(V(0, 0, zt));
    frameView();
    dirty = true;
  }
  function setPlanned(path) {
    const pts = [];
    for (const p of path || []) pts.push(p[0], p[1], p[2]);
    planned.geometry.dispose();
    planned.geometry = new THREE.BufferGeometry();
    planned.geometry.setAttribute('position', new THREE.Float32BufferAttribute(pts, 3));
    dirty = true;
  }
  function setTarget(p) {
    target.visible = !!p;
    if (p) target.position.set(p[0], p[1], p[2]);
    dirty = true;
  }
  function clearTrail() {
    trailN = 0;
    trailGeo.setDrawRange(0, 0);
    dirty = true;
  }
  // a telemetry sample with its pose: drawn at the next frame
  function push(m, at) {
    if (!m.pose) return;
    st.sample = m;
    st.arrived = at;
    st.samples += 1;
    performance.mark('tripod-sample', { startTime: at });
  }
  function extendTrail(p) {
    if (trailN >= N) return;
    const k = trailN * 3;
    if (trailN > 0) {
      const dx = p.x - trailPos[k - 3], dy = p.y - trailPos[k - 2], dz = p.z - trailPos[k - 1];
      if (dx * dx + dy * dy + dz * dz < 1e-6) return;  // (a millimetre apart at least)
    }
    trailPos[k] = p.x, trailPos[k + 1] = p.y, trailPos[k + 2] = p.z;
    trailN += 1;
    trailGeo.setDrawRange(0, trailN);
    trailGeo.attributes.position.needsUpdate = true;
  }

  function resize() {
    const w = Math.max(300, holder.clientWidth), h = Math.max(200, holder.clientHeight);
    renderer.setSize(w, h, false);
    renderer.domElement.style.width = `${w}px`;
    renderer.domElement.style.height = `${h}px`;
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    dirty = true;
  }
  window.addEventListener('resize', resize);
  resize();

  let lastLabel = performance.now();
  function frame(now) {
    const s = st.sample;
    if (s && s !== st.drawn) {
      mach.pose({ p: [s.pose.x, s.pose.y, s.pose.z], phi: s.pose.phi, yaw: s.turntable, F: s.forces || [null, null, null, null] });
      if (s.program && / running/.test(` ${s.words}`)) extendTrail(s.pose);
      dirty = true;
    }
    if (dirty) {
      renderer.render(scene, camera);
      const end = performance.now();
      st.frames += 1;
      st.frameTimes.push(end);
      if (st.frameTimes.length > 600) st.frameTimes.shift();
      if (s && s !== st.drawn) {
        st.latencies.push(end - st.arrived);
        if (st.latencies.length > 2000) st.latencies.shift();
        // (and from the station's sending it: the same machine's clock, the network and the page's queue included)
        if (s.sent) st.fromStation.push(performance.timeOrigin + end - s.sent * 1000);
        if (st.fromStation.length > 2000) st.fromStation.shift();
        performance.measure('tripod-sample-to-frame', { start: st.arrived, end });
        st.drawn = s;
      }
      dirty = false;
    }
    if (now - lastLabel > 1000) {
      lastLabel = now;
      const r = rate();
      // (decided in the first seconds, before anyone works with the page: a change of resolution
      // costs the page a few hundred milliseconds on a software renderer)
      if (!st.settled && st.samples > 60 && st.frames > 40) {
        if (r.fps < 40 && resolution > 0.5) {
          resolution = Math.max(0.5, resolution * 0.75);
          renderer.setPixelRatio(resolution);
          resize();
          st.checks = (st.checks || 0) + 1;
          if (st.checks >= 2) st.settled = true;
        } else st.settled = true;
      }
      fpsLabel.textContent = `${r.fps.toFixed(0)} frames/s · a sample ${r.station.p50.toFixed(0)} ms from the station to the screen (p50)` +
        (resolution < 1 ? ` · drawn at ${Math.round(resolution * 100)} % resolution` : '');
      performance.clearMarks('tripod-sample');
      performance.clearMeasures('tripod-sample-to-frame');
    }
    requestAnimationFrame(frame);
  }
  requestAnimationFrame(frame);

  // the drawing rate over the last second's frames, and the latencies' quantiles over the last 2000 samples
  function quantiles(xs) {
    const l = xs.slice().sort((a, b) => a - b), q = (p) => (l.length ? l[Math.min(l.length - 1, Math.floor(p * l.length))] : NaN);
    return { p50: q(0.5), p95: q(0.95), max: l.length ? l[l.length - 1] : NaN, n: l.length };
  }
  function rate() {
    const now = performance.now(), f = st.frameTimes.filter((t) => now - t <= 1000);
    return { fps: f.length, ...quantiles(st.latencies), station: quantiles(st.fromStation), resolution };
  }
  return {
    setArea, setPlanned, setTarget, clearTrail, push, rate, canvas: renderer.domElement,
    gripper: () => mach.gripperWorld(),
    gripperOnTable: () => [mach.gripper.position.x, mach.gripper.position.y, mach.gripper.position.z],
    stats: () => ({ frames: st.frames, samples: st.samples, settled: !!st.settled, ...rate() }),
    resetStats: () => { st.latencies = []; st.fromStation = []; st.frameTimes = []; st.frames = 0; st.samples = 0; },
  };
}
