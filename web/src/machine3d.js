// The tripod as three.js meshes, shared by the report's 3D view and the live console: the turntable,
// the tilting base, the four links as actuators (housing and rod), the hinges, the gripper, frame O,
// and the translucent service area. Frame O of the model: x along the tilt axis, y forward, z up; the
// base turns by phi about x, and everything turns with the turntable about z.
import * as THREE from 'three';

const ROD = 0x9aa3ad, HINGE = 0x30343b, BASE = 0x6b7785, TABLE = 0xb9c0c8;
export const V = (x, y, z) => new THREE.Vector3(x, y, z);

// a cylinder of unit height along y, placed between two points
// (lite: Lambert's shading and fewer facets, for a view drawn live on a software renderer)
let LITE = false;
function material(colour, roughness = 0.55, metalness = 0.2) {
  return LITE ? new THREE.MeshLambertMaterial({ color: colour }) : new THREE.MeshStandardMaterial({ color: colour, roughness, metalness });
}
export function segment(radius, colour) {
  return new THREE.Mesh(new THREE.CylinderGeometry(radius, radius, 1, LITE ? 10 : 20), material(colour));
}
const Y = new THREE.Vector3(0, 1, 0);
export function place(mesh, a, b) {
  const d = new THREE.Vector3().subVectors(b, a);
  const len = d.length();
  mesh.position.copy(a).addScaledVector(d, 0.5);
  mesh.scale.set(1, Math.max(len, 1e-6), 1);
  if (len > 0) mesh.quaternion.setFromUnitVectors(Y, d.multiplyScalar(1 / len));
}

// force ratio 0..1 to a colour: grey-green at rest, through amber, to red at the limit
export function forceColour(ratio) {
  const r = Math.min(1, Math.max(0, ratio));
  const c0 = new THREE.Color(0x5b8c5a), c1 = new THREE.Color(0xe0a030), c2 = new THREE.Color(0xd62728);
  return r < 0.5 ? c0.lerp(c1, r / 0.5) : c1.lerp(c2, (r - 0.5) / 0.5);
}
export const FORCE_LEGEND = [['link housing: force 0', '#5b8c5a'], ['half the limit', '#e0a030'], ['at the limit', '#d62728'], ['rod', '#9aa3ad']];

// lights for a scene the machine stands in
export function addLights(scene) {
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(3, -2, 5);
  scene.add(sun);
}

// the machine of robot (a robot's JSON: geometry, links, actuator) added to scene; pose(s) places it
// for a sample {p: [x, y, z], phi, yaw, F: [4] or nulls}
export function addMachine(scene, robot, { lite = false } = {}) {
  LITE = lite;
  const g = robot.geometry, fmax = robot.actuator.force_max;
  const lmin = robot.links.map((l) => l.min);
  const R = Math.max(g.OB, g.OK) + 0.25, zt = -g.DK - 0.14;
  const table = new THREE.Group();
  scene.add(table);
  const disk = new THREE.Mesh(new THREE.CylinderGeometry(R, R, 0.06, lite ? 32 : 64), material(TABLE, 0.8, 0));
  disk.rotation.x = Math.PI / 2;
  disk.position.z = zt - 0.03;
  table.add(disk);
  const grid = new THREE.GridHelper(6, 30, 0xc5ccd5, 0xdde2e8);
  grid.rotation.x = Math.PI / 2;
  grid.position.z = zt - 0.061;
  scene.add(grid);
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
  const lever = new THREE.Mesh(new THREE.BoxGeometry(0.09, 0.05, g.OA), material(BASE, 0.6, 0));
  lever.position.z = g.OA / 2;
  base.add(lever);
  const plate = new THREE.Mesh(new THREE.BoxGeometry(2 * g.OB + 0.1, 0.16, 0.035), material(BASE, 0.6, 0));
  base.add(plate);
  // hinges
  const hingeMat = material(HINGE, 0.4, 0.4);
  const ball = (r) => new THREE.Mesh(new THREE.SphereGeometry(r, lite ? 12 : 24, lite ? 8 : 16), hingeMat);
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
  const gm = material(0x222831, 0.5, 0);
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
      const F = s.F ? s.F[i] : null;
      links[i].housing.material.color.copy(F === null || F === undefined ? new THREE.Color(0x999999) : forceColour(Math.abs(F) / fmax));
    });
  }
  function gripperWorld() {
    table.updateMatrixWorld(true);
    const w = gripper.getWorldPosition(new THREE.Vector3());
    return [w.x, w.y, w.z];
  }
  return { table, pose, gripper, hA, ball, Dp, zt, gripperWorld };
}

// the service area's boundary mesh {v, f} as a translucent surface on the turntable; its bounds
export function addServiceArea(table, mesh, { doubleSided = true } = {}) {
  if (!mesh || !mesh.f.length) return new THREE.Box3(V(-1, 0, -1), V(1, 1.5, 1.5));
  const geo = new THREE.BufferGeometry();
  geo.setAttribute('position', new THREE.Float32BufferAttribute(mesh.v, 3));
  geo.setIndex(mesh.f);
  geo.computeVertexNormals();
  const area = new THREE.Mesh(geo, new THREE.MeshLambertMaterial({ color: 0x4a90d9, transparent: true, opacity: doubleSided ? 0.13 : 0.2, depthWrite: false, side: doubleSided ? THREE.DoubleSide : THREE.FrontSide }));
  area.renderOrder = 2;
  table.add(area);
  geo.computeBoundingBox();
  return geo.boundingBox.clone();
}
