// A target chosen in the service area's sections (Fig. 3): the plane z = const seen from above (x to the
// right, y up) or x = const seen from the side (y to the right, z up), at the slider's value. The
// section's boundary comes from the station; a point is inside by the even-odd rule over its closed
// curves. A click picks the two coordinates in the plane; the slider gives the third.

export function createSection(canvas, bounds, onPick) {
  const ctx = canvas.getContext('2d');
  const st = { axis: 'z', value: 0.2, curves: [], target: null, nearest: null, hover: null };
  // the plane's two axes: indices into [x, y, z]
  const axesOf = (axis) => (axis === 'z' ? [0, 1] : [1, 2]);
  const names = ['x', 'y', 'z'];

  function frame() {
    const [a, b] = axesOf(st.axis);
    const lo = [bounds.min[a] - 0.1, bounds.min[b] - 0.1], hi = [bounds.max[a] + 0.1, bounds.max[b] + 0.1];
    const W = canvas.width, H = canvas.height, pad = 26;
    const s = Math.min((W - 2 * pad) / (hi[0] - lo[0]), (H - 2 * pad) / (hi[1] - lo[1]));
    const ox = (W - s * (hi[0] - lo[0])) / 2, oy = (H - s * (hi[1] - lo[1])) / 2;
    return {
      a, b, lo, hi, s,
      toPx: (u, v) => [ox + (u - lo[0]) * s, H - oy - (v - lo[1]) * s],
      fromPx: (px, py) => [lo[0] + (px - ox) / s, lo[1] + (H - oy - py) / s],
    };
  }

  function curveUV(c, a, b) {
    const arr = [c[0], c[1], c[2]];
    return arr[a].map((_, k) => [arr[a][k], arr[b][k]]);
  }
  function inside(u, v) {
    const { a, b } = frame();
    let n = 0;
    for (const c of st.curves) {
      const pts = curveUV(c, a, b);
      for (let i = 0, j = pts.length - 1; i < pts.length; j = i++) {
        const [ui, vi] = pts[i], [uj, vj] = pts[j];
        if ((vi > v) !== (vj > v) && u < ((uj - ui) * (v - vi)) / (vj - vi) + ui) n += 1;
      }
    }
    return n % 2 === 1;
  }

  function draw() {
    const f = frame(), W = canvas.width, H = canvas.height;
    ctx.clearRect(0, 0, W, H);
    ctx.fillStyle = '#fbfcfd';
    ctx.fillRect(0, 0, W, H);
    // grid every 0.5 m, with labels
    ctx.strokeStyle = '#e3e7ec';
    ctx.fillStyle = '#8893a0';
    ctx.font = '10px sans-serif';
    for (let u = Math.ceil(f.lo[0] * 2) / 2; u <= f.hi[0]; u += 0.5) {
      const [x] = f.toPx(u, 0);
      ctx.beginPath(); ctx.moveTo(x, 0); ctx.lineTo(x, H); ctx.stroke();
      ctx.fillText(u.toFixed(1), x + 2, H - 3);
    }
    for (let v = Math.ceil(f.lo[1] * 2) / 2; v <= f.hi[1]; v += 0.5) {
      const [, y] = f.toPx(0, v);
      ctx.beginPath(); ctx.moveTo(0, y); ctx.lineTo(W, y); ctx.stroke();
      ctx.fillText(v.toFixed(1), 2, y - 2);
    }
    ctx.fillText(`${names[f.a]} [m] →   ${names[f.b]} [m] ↑   (${st.axis} = ${st.value.toFixed(2)} m)`, W - 220, 12);
    // the section: filled, even-odd
    ctx.beginPath();
    for (const c of st.curves) {
      const pts = curveUV(c, f.a, f.b);
      pts.forEach(([u, v], k) => {
        const [x, y] = f.toPx(u, v);
        if (k) ctx.lineTo(x, y); else ctx.moveTo(x, y);
      });
      ctx.closePath();
    }
    ctx.fillStyle = 'rgba(74,144,217,0.28)';
    ctx.fill('evenodd');
    ctx.strokeStyle = '#2f6fb5';
    ctx.lineWidth = 1.2;
    ctx.stroke();
    if (!st.curves.length) {
      ctx.fillStyle = '#55606e';
      ctx.font = '13px sans-serif';
      ctx.fillText(st.loading ? 'computing the section…' : 'this plane misses the service area', 20, H / 2);
    }
    const mark = (p, colour, cross) => {
      if (!p) return;
      const [x, y] = f.toPx(p[f.a], p[f.b]);
      ctx.strokeStyle = colour;
      ctx.lineWidth = 2;
      ctx.beginPath();
      if (cross) { ctx.moveTo(x - 6, y - 6); ctx.lineTo(x + 6, y + 6); ctx.moveTo(x - 6, y + 6); ctx.lineTo(x + 6, y - 6); }
      else ctx.arc(x, y, 6, 0, 2 * Math.PI);
      ctx.stroke();
    };
    // the target: on this plane, orange inside and a red cross outside; off the plane, grey
    if (st.target) {
      const onPlane = Math.abs(st.target[st.axis === 'z' ? 2 : 0] - st.value) < 0.005;
      st.targetInside = onPlane && st.curves.length > 0 && inside(st.target[f.a], st.target[f.b]);
      mark(st.target, !onPlane ? '#8893a0' : st.targetInside ? '#e07b00' : '#c0111f', onPlane && !st.targetInside && !st.loading);
    }
    if (st.nearest) mark(st.nearest, '#2f7d3a', false);
    if (st.gripper) {
      const [x, y] = f.toPx(st.gripper[f.a], st.gripper[f.b]);
      ctx.fillStyle = '#222831';
      ctx.fillRect(x - 3, y - 3, 6, 6);
    }
  }

  function eventUV(e) {
    const r = canvas.getBoundingClientRect();
    return frame().fromPx(((e.clientX - r.left) * canvas.width) / r.width, ((e.clientY - r.top) * canvas.height) / r.height);
  }
  canvas.addEventListener('pointerdown', (e) => {
    e.preventDefault();
    const [u, v] = eventUV(e), f = frame();
    const p = [0, 0, 0];
    p[f.a] = Math.round(u * 1000) / 1000, p[f.b] = Math.round(v * 1000) / 1000;
    p[st.axis === 'z' ? 2 : 0] = st.value;
    onPick(p, inside(u, v));
  });

  return {
    state: st,
    draw,
    inside: (p) => { const f = frame(); return inside(p[f.a], p[f.b]); },
    setSection(axis, value, curves) { st.axis = axis; st.value = value; st.curves = curves; st.loading = false; draw(); },
    setLoading() { st.loading = true; st.curves = []; draw(); },
    setTarget(p, isInside) { st.target = p; st.targetInside = isInside; draw(); },
    setNearest(p) { st.nearest = p; draw(); },
    setGripper(p) { st.gripper = p; },
    // where on the page a point of the plane is (for a test to click as a person would)
    pagePoint(u, v) {
      const f = frame(), [x, y] = f.toPx(u, v), r = canvas.getBoundingClientRect();
      return { x: r.left + (x * r.width) / canvas.width, y: r.top + (y * r.height) / canvas.height };
    },
  };
}
