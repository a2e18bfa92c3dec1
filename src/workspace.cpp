#include "tripod/workspace.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <utility>

#include <Eigen/Geometry>

#include "roots.hpp"

namespace tripod {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2 * std::numbers::pi;

// samples of the hinge cone at A per turn; roots between samples are refined
constexpr int kConeSamples = 64;

struct CircleTable {
  std::array<double, kConeSamples> theta{}, c{}, s{};
  CircleTable() {
    for (int i = 0; i < kConeSamples; ++i) {
      theta[i] = -kPi + kTwoPi * i / kConeSamples;
      c[i] = std::cos(theta[i]);
      s[i] = std::sin(theta[i]);
    }
  }
};
const CircleTable& circle_table() {
  static const CircleTable t;
  return t;
}

// the arc where a + b cos(theta) + c sin(theta) >= 0
// (b = 0 or c = 0, as for link 1 and the assembly, skip hypot and atan2: the values are theirs, as
// C specifies them, and acos(-0) is pi / 2)
IntervalSet trig_arc(double a, double b, double c) {
  const double h = b == 0 ? std::abs(c) : c == 0 ? std::abs(b) : std::hypot(b, c);
  if (!(h > 1e-300)) return a >= 0 ? IntervalSet::circle() : IntervalSet::empty();
  const double k = -a / h;
  if (k <= -1) return IntervalSet::circle();
  if (k > 1) return IntervalSet::empty();
  const double th0 = b == 0 ? std::copysign(kPi / 2, c) : c == 0 ? (b > 0 ? c : std::copysign(kPi, c)) : std::atan2(c, b);
  const double w = a == 0 ? kPi / 2 : std::acos(k);
  return IntervalSet::arc(th0 - w, th0 + w);
}

// the arcs where link 1's direction stays within hinge A's cone
IntervalSet cone_A_arcs(const Robot& r, double x, double rho) {
  const HingeLimit& h = r.hinge(HingeId::A);
  const double OA = r.spec.OA;
  const double ax = h.axis.x(), au = h.axis.y(), av = h.axis.z(), cth = h.cos_half_angle;
  const double k0 = x * x + rho * rho + OA * OA;
  // the cone's margin at theta, and its derivative in theta (q = l1, > 0 but where link 1 would have no
  // length: there the step is not finite and the bracket is halved)
  auto fd = [&](double th) {
    const double c = std::cos(th), s = std::sin(th);
    const double q = std::sqrt(std::max(0.0, k0 - 2 * OA * rho * s));
    return std::pair{x * ax + rho * au * c + (rho * s - OA) * av - cth * q, -rho * au * s + rho * av * c + cth * OA * rho * c / q};
  };
  const CircleTable& t = circle_table();
  std::array<double, kConeSamples> fv{};
  int pos = 0;
  for (int i = 0; i < kConeSamples; ++i) {
    fv[i] = x * ax + rho * au * t.c[i] + (rho * t.s[i] - OA) * av -
            cth * std::sqrt(std::max(0.0, k0 - 2 * OA * rho * t.s[i]));
    pos += fv[i] >= 0;
  }
  if (pos == kConeSamples) return IntervalSet::circle();
  if (pos == 0) return IntervalSet::empty();
  // roots: rising (an arc starts) and falling (an arc ends), in increasing angle
  std::array<double, kConeSamples> start{}, stop{};
  int ns = 0, ne = 0;
  int first_start_index = -1;
  for (int i = 0; i < kConeSamples; ++i) {
    const int j = (i + 1) % kConeSamples;
    const double ta = t.theta[i], tb = t.theta[i] + kTwoPi / kConeSamples;
    if (fv[i] < 0 && fv[j] >= 0) {
      if (first_start_index < 0) first_start_index = ne;
      start[ns++] = detail::newton_bracketed(fd, ta, tb, fv[i], fv[j]);
    } else if (fv[i] >= 0 && fv[j] < 0) {
      stop[ne++] = detail::newton_bracketed(fd, ta, tb, fv[i], fv[j]);
    }
  }
  // pair each start with the first stop after it, going round the circle
  IntervalSet out;
  for (int k = 0; k < ns; ++k) {
    double best = 1e300;
    for (int m = 0; m < ne; ++m) {
      double e = stop[m];
      while (e < start[k]) e += kTwoPi;
      best = std::min(best, e);
    }
    const IntervalSet a = IntervalSet::arc(start[k], best);
    for (const auto& iv : a) out.add(iv.lo, iv.hi);
  }
  return out;
}

Vec3 point_at(double x, double rho, double theta) {
  return Vec3(x, rho * std::cos(theta), rho * std::sin(theta));
}

// summed amount of a list of violations, hinge angles weighted by their link's length
double total_violation(const std::vector<Violation>& vs, const Lengths& l) {
  double t = 0;
  for (const auto& v : vs) t += v.kind == Violation::Kind::hinge ? v.amount * l[v.link - 1] : v.amount;
  return t;
}

}  // namespace

XRange x_extent(const Robot& r) {
  const double OB = r.spec.OB;
  return {std::max(OB - r.length(2).max, -OB - r.length(3).max),
          std::min(OB + r.length(2).max, -OB + r.length(3).max)};
}

Interval rho2_extent(const Robot& r, double x) {
  const double OB = r.spec.OB;
  const double d2 = (x - OB) * (x - OB), d3 = (x + OB) * (x + OB);
  const Range& l2 = r.length(2);
  const Range& l3 = r.length(3);
  const double lo = std::max({l2.min * l2.min - d2, l3.min * l3.min - d3, 0.0});
  const double hi = std::min(l2.max * l2.max - d2, l3.max * l3.max - d3);
  return {lo, hi};
}

namespace {
// base_arcs, with hinge A's cone (cone_A) or without it
IntervalSet base_arcs_of(const Robot& r, double x, double rho, bool cone_A) {
  const double OA = r.spec.OA, OB = r.spec.OB;
  const double rho2 = rho * rho;
  const double l2s = (x - OB) * (x - OB) + rho2, l3s = (x + OB) * (x + OB) + rho2;
  const Range& L1 = r.length(1);
  const Range& L2 = r.length(2);
  const Range& L3 = r.length(3);
  if (l2s < L2.min * L2.min || l2s > L2.max * L2.max || l3s < L3.min * L3.min || l3s > L3.max * L3.max)
    return IntervalSet::empty();
  // link 1: l1^2 = x^2 + rho^2 + OA^2 - 2 OA rho sin(theta)
  const double k0 = x * x + rho2 + OA * OA;
  IntervalSet s = trig_arc(k0 - L1.min * L1.min, 0, -2 * OA * rho)
                      .intersect(trig_arc(L1.max * L1.max - k0, 0, 2 * OA * rho));
  // the assembly's side of the base's plane: u = rho cos(theta) >= 0 on the working branch (the
  // lengths are the same on both sides; the hinges, when on, exclude the other side too)
  if (!s.is_empty()) s = s.intersect(trig_arc(0, r.spec.assembly == Branch::working ? rho : -rho, 0));
  if (s.is_empty() || !r.spec.hinge_limits) return s;
  // hinge cones at B and C: (M_b - B) . axis >= l2 cos(half angle)
  if (r.hinge_active(HingeId::B)) {
    const HingeLimit& h = r.hinge(HingeId::B);
    s = s.intersect(trig_arc((x - OB) * h.axis.x() - std::sqrt(l2s) * h.cos_half_angle, rho * h.axis.y(),
                             rho * h.axis.z()));
  }
  if (r.hinge_active(HingeId::C)) {
    const HingeLimit& h = r.hinge(HingeId::C);
    s = s.intersect(trig_arc((x + OB) * h.axis.x() - std::sqrt(l3s) * h.cos_half_angle, rho * h.axis.y(),
                             rho * h.axis.z()));
  }
  if (cone_A && !s.is_empty() && r.hinge_active(HingeId::A)) s = s.intersect(cone_A_arcs(r, x, rho));
  return s;
}

// feasible_phi from the base's arcs with or without hinge A's cone
IntervalSet feasible_phi_of(const Robot& r, const Vec3& p, bool cone_A) {
  const double rho = std::hypot(p.y(), p.z());
  const double th = std::atan2(p.z(), p.y());
  const IntervalSet b = base_arcs_of(r, p.x(), rho, cone_A);
  IntervalSet out;
  const IntervalSet range = IntervalSet::of(r.phi_range.min, r.phi_range.max);
  for (const auto& iv : b)
    for (int k = -2; k <= 2; ++k) {
      const IntervalSet w = IntervalSet::of(th - iv.hi + k * kTwoPi, th - iv.lo + k * kTwoPi).intersect(range);
      for (const auto& j : w) out.add(j.lo, j.hi);
    }
  return out;
}
}  // namespace

IntervalSet base_arcs(const Robot& r, double x, double rho) { return base_arcs_of(r, x, rho, true); }

IntervalSet world_arcs(const Robot& r, double x, double rho, const PhiChoice& phi) {
  const IntervalSet b = base_arcs(r, x, rho);
  if (phi) return b.dilate_arcs(*phi, *phi);
  return b.dilate_arcs(r.phi_range.min, r.phi_range.max);
}

IntervalSet feasible_phi(const Robot& r, const Vec3& p) { return feasible_phi_of(r, p, true); }

IntervalSet feasible_phi_but_cone_A(const Robot& r, const Vec3& p) { return feasible_phi_of(r, p, false); }

bool contains(const Robot& r, const Vec3& p, const PhiChoice& phi) {
  if (!p.allFinite()) return false;
  if (!phi) return !feasible_phi(r, p).is_empty();
  if (!r.phi_range.contains(*phi)) return false;
  const double rho = std::hypot(p.y(), p.z());
  return base_arcs(r, p.x(), rho).contains_angle(std::atan2(p.z(), p.y()) - *phi);
}

std::optional<double> verified_tilt(const Robot& r, const Vec3& p, const PhiChoice& phi) {
  if (phi) {
    if (check_limits(r, Pose{p, *phi}).empty()) return *phi;
    return std::nullopt;
  }
  // the middle of each window, widest first
  const IntervalSet f = feasible_phi(r, p);
  std::array<const Interval*, IntervalSet::kMax> order{};
  int n = 0;
  for (const auto& iv : f) order[n++] = &iv;
  std::sort(order.begin(), order.begin() + n, [](const Interval* a, const Interval* b) { return a->length() > b->length(); });
  for (int i = 0; i < n; ++i) {
    const double mid = 0.5 * (order[i]->lo + order[i]->hi);
    if (check_limits(r, Pose{p, mid}).empty()) return mid;
  }
  return std::nullopt;
}

Membership classify(const Robot& r, const Vec3& p, const PhiChoice& phi) {
  Membership m;
  if (phi) {
    m.phi = *phi;
    m.reasons = check_limits(r, Pose{p, *phi});
    m.inside = m.reasons.empty();
    m.phi_out_of_range = !r.phi_range.contains(*phi);
    return m;
  }
  if (const auto t = verified_tilt(r, p, std::nullopt)) {
    m.phi = *t;
    m.inside = true;
    return m;
  }
  // outside: the tilt that comes closest, by a scan and a golden-section refinement
  auto cost = [&](double ph) {
    const Pose q{p, ph};
    const Lengths l = inverse_kinematics(r, q);
    return total_violation(check_limits(r, q, l), l);
  };
  const int n = 256;
  const double a = r.phi_range.min, b = r.phi_range.max;
  int ib = 0;
  double cb = 1e300;
  for (int i = 0; i <= n; ++i) {
    const double c = cost(a + (b - a) * i / n);
    if (c < cb) cb = c, ib = i;
  }
  double lo = a + (b - a) * std::max(ib - 1, 0) / n, hi = a + (b - a) * std::min(ib + 1, n) / n;
  const double g = 0.5 * (std::sqrt(5.0) - 1);
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo), f1 = cost(x1), f2 = cost(x2);
  for (int k = 0; k < 60; ++k) {
    if (f1 < f2) hi = x2, x2 = x1, f2 = f1, x1 = hi - g * (hi - lo), f1 = cost(x1);
    else lo = x1, x1 = x2, f1 = f2, x2 = lo + g * (hi - lo), f2 = cost(x2);
  }
  const double pm = 0.5 * (lo + hi);
  m.phi = cost(pm) <= cb ? pm : a + (b - a) * ib / n;
  m.reasons = check_limits(r, Pose{p, m.phi});
  m.inside = m.reasons.empty();
  return m;
}

double volume_at(const Robot& r, const PhiChoice& phi, int n) {
  if (phi && !r.phi_range.contains(*phi)) return 0;
  const XRange xr = x_extent(r);
  const double dx = (xr.hi - xr.lo) / n;
  double v = 0;
  for (int i = 0; i < n; ++i) {
    const double x = xr.lo + (i + 0.5) * dx;
    const Interval w = rho2_extent(r, x);
    if (w.lo >= w.hi) continue;
    const double dw = (w.hi - w.lo) / n;
    double row = 0;
    for (int j = 0; j < n; ++j) row += world_arcs(r, x, std::sqrt(w.lo + (j + 0.5) * dw), phi).measure();
    v += 0.5 * row * dw * dx;
  }
  return v;
}

VolumeResult volume(const Robot& r, const PhiChoice& phi, int n, const Progress& progress) {
  n = std::max(8, n + (n % 4 ? 4 - n % 4 : 0));
  VolumeResult out;
  out.n = n;
  if (phi && !r.phi_range.contains(*phi)) return out;
  const XRange xr = x_extent(r);
  const double dx = (xr.hi - xr.lo) / n;
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  double v = 0;
  for (int i = 0; i < n; ++i) {
    const double x = xr.lo + (i + 0.5) * dx;
    const Interval w = rho2_extent(r, x);
    if (w.lo < w.hi) {
      const double dw = (w.hi - w.lo) / n;
      double row = 0;
      for (int j = 0; j < n; ++j) {
        const double rho = std::sqrt(w.lo + (j + 0.5) * dw);
        const IntervalSet arcs = world_arcs(r, x, rho, phi);
        if (arcs.is_empty()) continue;
        row += arcs.measure();
        lo.x() = std::min(lo.x(), x), hi.x() = std::max(hi.x(), x);
        for (const auto& a : arcs) {
          // extremes of y = rho cos, z = rho sin over the arc: its ends and the axis crossings inside
          const double cand[] = {a.lo, a.hi, -kPi, -kPi / 2, 0, kPi / 2, kPi};
          for (double th : cand) {
            if (th < a.lo || th > a.hi) continue;
            const double y = rho * std::cos(th), z = rho * std::sin(th);
            lo.y() = std::min(lo.y(), y), hi.y() = std::max(hi.y(), y);
            lo.z() = std::min(lo.z(), z), hi.z() = std::max(hi.z(), z);
          }
        }
      }
      v += 0.5 * row * dw * dx;
    }
    if (progress) progress(0.8 * (i + 1) / n);
  }
  out.volume = v;
  // the midpoint rule's error is not monotone in n here (kinks where limits switch): take the larger
  // of the last two differences
  const double v2 = volume_at(r, phi, n / 2), v4 = volume_at(r, phi, n / 4);
  out.error_estimate = std::max(std::abs(v - v2), std::abs(v2 - v4));
  if (progress) progress(1.0);
  if (v > 0) out.min = lo, out.max = hi;
  return out;
}

namespace {

// the boundary point on the segment a (inside) -> b (outside), by bisection
template <class In>
Vec3 bisect(const In& inside, Vec3 a, Vec3 b, int iters) {
  for (int k = 0; k < iters; ++k) {
    const Vec3 m = 0.5 * (a + b);
    (inside(m) ? a : b) = m;
  }
  return 0.5 * (a + b);
}

constexpr int kBisect = 18;

}  // namespace

Mesh boundary_mesh(const Robot& r, const PhiChoice& phi, int n, const Progress& progress) {
  Mesh mesh;
  n = std::max(n, 4);
  const VolumeResult vr = volume(r, phi, 64);
  if (vr.volume <= 0) return mesh;
  // the grid: the bounds padded by two cells
  const Vec3 ext = vr.max - vr.min;
  const Vec3 h = ext / (n - 4);
  const Vec3 o = vr.min - 2 * h;
  const int nv = n + 1;
  auto idx = [&](int i, int j, int k) { return (static_cast<long>(k) * nv + j) * nv + i; };
  auto pos = [&](long id) {
    const long i = id % nv, j = (id / nv) % nv, k = id / (static_cast<long>(nv) * nv);
    return Vec3(o.x() + i * h.x(), o.y() + j * h.y(), o.z() + k * h.z());
  };
  auto inside = [&](const Vec3& p) { return contains(r, p, phi); };
  std::vector<char> in(static_cast<size_t>(nv) * nv * nv);
  for (int k = 0; k < nv; ++k) {
    for (int j = 0; j < nv; ++j)
      for (int i = 0; i < nv; ++i) in[idx(i, j, k)] = inside(pos(idx(i, j, k)));
    if (progress) progress(0.5 * (k + 1) / nv);
  }
  std::unordered_map<long long, int> edge_vertex;
  auto vertex_on = [&](long a, long b) {  // a inside, b outside
    const long long key = a < b ? (static_cast<long long>(a) << 32) | b : (static_cast<long long>(b) << 32) | a;
    auto it = edge_vertex.find(key);
    if (it != edge_vertex.end()) return it->second;
    mesh.vertices.push_back(bisect(inside, pos(a), pos(b), kBisect));
    const int id = static_cast<int>(mesh.vertices.size()) - 1;
    edge_vertex.emplace(key, id);
    return id;
  };
  // a triangle wound so that its normal points from `in_pt` towards `out_pt`
  auto emit = [&](int a, int b, int c, const Vec3& in_pt, const Vec3& out_pt) {
    const Vec3& A = mesh.vertices[a];
    const Vec3 nrm = (mesh.vertices[b] - A).cross(mesh.vertices[c] - A);
    if (nrm.dot(out_pt - in_pt) < 0) std::swap(b, c);
    if (a != b && b != c && a != c) mesh.triangles.push_back({a, b, c});
  };
  // Freudenthal split of a cube into six tetrahedra about its diagonal 0-6
  static const int corner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                                   {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  static const int tets[6][4] = {{0, 5, 1, 6}, {0, 1, 2, 6}, {0, 2, 3, 6},
                                 {0, 3, 7, 6}, {0, 7, 4, 6}, {0, 4, 5, 6}};
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        long v[8];
        int count = 0;
        for (int c = 0; c < 8; ++c) {
          v[c] = idx(i + corner[c][0], j + corner[c][1], k + corner[c][2]);
          count += in[v[c]];
        }
        if (count == 0 || count == 8) continue;
        for (const auto& t : tets) {
          long ins[4], outs[4];
          int ni = 0, no = 0;
          for (int c = 0; c < 4; ++c) (in[v[t[c]]] ? ins[ni++] : outs[no++]) = v[t[c]];
          if (ni == 0 || no == 0) continue;
          if (ni == 1) {
            emit(vertex_on(ins[0], outs[0]), vertex_on(ins[0], outs[1]), vertex_on(ins[0], outs[2]), pos(ins[0]),
                 (pos(outs[0]) + pos(outs[1]) + pos(outs[2])) / 3);
          } else if (no == 1) {
            emit(vertex_on(ins[0], outs[0]), vertex_on(ins[1], outs[0]), vertex_on(ins[2], outs[0]),
                 (pos(ins[0]) + pos(ins[1]) + pos(ins[2])) / 3, pos(outs[0]));
          } else {
            // two in, two out: a quad split in two triangles
            const int a = vertex_on(ins[0], outs[0]), b = vertex_on(ins[0], outs[1]);
            const int c = vertex_on(ins[1], outs[1]), d = vertex_on(ins[1], outs[0]);
            const Vec3 pin = 0.5 * (pos(ins[0]) + pos(ins[1])), pout = 0.5 * (pos(outs[0]) + pos(outs[1]));
            emit(a, b, c, pin, pout);
            emit(a, c, d, pin, pout);
          }
        }
      }
    if (progress) progress(0.5 + 0.5 * (k + 1) / n);
  }
  return mesh;
}

Section section(const Robot& r, const PhiChoice& phi, char axis, double value, int n) {
  Section s;
  s.axis = axis;
  s.value = value;
  n = std::max(n, 4);
  const VolumeResult vr = volume(r, phi, 64);
  if (vr.volume <= 0) return s;
  // the two in-plane axes
  const int ax = axis == 'x' ? 0 : axis == 'y' ? 1 : 2;
  const int ua = ax == 0 ? 1 : 0, va = ax == 2 ? 1 : 2;
  const double hu = (vr.max[ua] - vr.min[ua]) / (n - 4), hv = (vr.max[va] - vr.min[va]) / (n - 4);
  const double ou = vr.min[ua] - 2 * hu, ov = vr.min[va] - 2 * hv;
  const int nv = n + 1;
  auto pos = [&](long id) {
    Vec3 p;
    p[ax] = value;
    p[ua] = ou + (id % nv) * hu;
    p[va] = ov + (id / nv) * hv;
    return p;
  };
  auto inside = [&](const Vec3& p) { return contains(r, p, phi); };
  std::vector<char> in(static_cast<size_t>(nv) * nv);
  for (long id = 0; id < static_cast<long>(in.size()); ++id) in[id] = inside(pos(id));
  // marching triangles: each square split along one diagonal; a segment per mixed triangle
  std::vector<std::array<long long, 2>> seg_edges;
  std::unordered_map<long long, Vec3> edge_point;
  auto key = [](long a, long b) {
    return a < b ? (static_cast<long long>(a) << 32) | b : (static_cast<long long>(b) << 32) | a;
  };
  auto point_on = [&](long a, long b) {  // a inside, b outside
    const long long k = key(a, b);
    if (!edge_point.count(k)) edge_point.emplace(k, bisect(inside, pos(a), pos(b), kBisect + 8));
    return k;
  };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const long c00 = static_cast<long>(j) * nv + i, c10 = c00 + 1, c01 = c00 + nv, c11 = c01 + 1;
      const long tris[2][3] = {{c00, c10, c11}, {c00, c11, c01}};
      for (const auto& t : tris) {
        long ins[3], outs[3];
        int ni = 0, no = 0;
        for (long v : t) (in[v] ? ins[ni++] : outs[no++]) = v;
        if (ni == 0 || no == 0) continue;
        if (ni == 1) seg_edges.push_back({point_on(ins[0], outs[0]), point_on(ins[0], outs[1])});
        else seg_edges.push_back({point_on(ins[0], outs[0]), point_on(ins[1], outs[0])});
      }
    }
  // chain segments through their shared edge points into polylines
  std::unordered_map<long long, std::vector<int>> at;
  for (int i = 0; i < static_cast<int>(seg_edges.size()); ++i)
    for (long long e : seg_edges[i]) at[e].push_back(i);
  std::vector<char> used(seg_edges.size(), 0);
  for (int start = 0; start < static_cast<int>(seg_edges.size()); ++start) {
    if (used[start]) continue;
    used[start] = 1;
    std::vector<long long> chain{seg_edges[start][0], seg_edges[start][1]};
    // extend forwards from the tail, then backwards from the head
    for (int dir = 0; dir < 2; ++dir) {
      while (true) {
        const long long tail = chain.back();
        int next = -1;
        for (int c : at[tail])
          if (!used[c]) next = c;
        if (next < 0) break;
        used[next] = 1;
        chain.push_back(seg_edges[next][0] == tail ? seg_edges[next][1] : seg_edges[next][0]);
      }
      std::reverse(chain.begin(), chain.end());
    }
    std::vector<Vec3> curve;
    curve.reserve(chain.size());
    for (long long e : chain) curve.push_back(edge_point.at(e));
    s.curves.push_back(std::move(curve));
  }
  return s;
}

namespace {

// the robot with every limit pulled in by d ([m] for lengths, [rad] for hinge cones): its service
// area lies inside the true one with a margin that rounding cannot spoil
Outcome<Robot> shrunk(const Robot& r, double d) {
  RobotSpec s = r.spec;
  for (auto& rg : s.length) rg.min += d, rg.max -= d;
  for (auto& h : s.hinge) h.half_angle -= d;
  return make_robot(s);
}

}  // namespace

Outcome<Vec3> nearest_point(const Robot& robot, const Vec3& P, const PhiChoice& phi) {
  if (!P.allFinite() || P.cwiseAbs().maxCoeff() > 1e6)
    return Error{Error::Code::invalid_argument, "the point must be finite and within 1e6 m"};
  if (verified_tilt(robot, P, phi)) return P;
  if (phi && !robot.phi_range.contains(*phi))
    return Error{Error::Code::not_reachable, "the tilt is outside the range link 4 allows"};
  // search the service area of a robot whose limits are pulled in by 1e-11: what it finds is strictly
  // reachable, and farther than the true nearest point by about 1e-11 m (more in the tip of a thin
  // wedge, where the pulled-in walls meet further back: 1e-11 / the wedge's angle)
  const auto inner = shrunk(robot, 1e-11);
  if (!inner) return inner.error();
  const Robot& r = *inner;
  PhiChoice phi_in = phi;
  if (phi) phi_in = std::clamp(*phi, r.phi_range.min, r.phi_range.max);
  const XRange xr = x_extent(r);
  const double thP = std::atan2(P.z(), P.y());
  struct Cand {
    double d2 = 1e300;
    double x = 0, t = 0;
    Vec3 p = Vec3::Zero();
  };
  // the best point at (x, t): t in [0, 1] spans the rho^2 interval links 2 and 3 allow
  auto eval = [&](double x, double t) {
    Cand c;
    c.x = x, c.t = t;
    const Interval w = rho2_extent(r, x);
    if (w.lo > w.hi) return c;
    const double rho = std::sqrt(std::max(0.0, w.lo + t * (w.hi - w.lo)));
    const IntervalSet arcs = world_arcs(r, x, rho, phi_in);
    for (const auto& a : arcs) {
      const double p = thP - kTwoPi * std::round((thP - 0.5 * (a.lo + a.hi)) / kTwoPi);  // nearest copy
      const Vec3 q = point_at(x, rho, std::clamp(p, a.lo, a.hi));
      const double d2 = (q - P).squaredNorm();
      if (d2 < c.d2) c.d2 = d2, c.p = q;
    }
    return c;
  };
  // a coarse grid over (x, t), ends included
  const int N = 64;
  std::vector<Cand> coarse;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) {
      Cand c = eval(xr.lo + (xr.hi - xr.lo) * i / (N - 1), static_cast<double>(j) / (N - 1));
      if (c.d2 < 1e300) coarse.push_back(c);
    }
  if (coarse.empty()) return Error{Error::Code::not_reachable, "the service area is empty"};
  std::sort(coarse.begin(), coarse.end(), [](const Cand& a, const Cand& b) { return a.d2 < b.d2; });
  // local refinement by zooming grids: each level a 13 x 13 grid over a window about the best point
  // so far, the window half the last. Unlike a pattern search this keeps sampling around the
  // best point, so it follows the thin wedges where two limits meet. Starts: the best coarse points
  // and the target's own (x, t), which finds the boundary when the target lies just outside it.
  std::vector<Cand> starts(coarse.begin(), coarse.begin() + std::min<size_t>(2, coarse.size()));
  {
    const Interval w = rho2_extent(r, P.x());
    const double rho2 = P.y() * P.y() + P.z() * P.z();
    Cand own;
    own.x = std::clamp(P.x(), xr.lo, xr.hi);
    own.t = w.hi > w.lo ? std::clamp((rho2 - w.lo) / (w.hi - w.lo), 0.0, 1.0) : 0.5;
    starts.push_back(own);  // d2 stays "none found" until a grid point is reachable
  }
  Cand best = coarse.front();
  const int G = 6;  // grid points each side of the centre
  auto zoom = [&](Cand cur, bool fixed_centre) {
    double hx = 2 * (xr.hi - xr.lo) / (N - 1), ht = 2.0 / (N - 1);
    const double cx = cur.x, ct = cur.t;
    for (int level = 0; level < 60 && hx > 1e-11; ++level) {
      const double ox = fixed_centre ? cx : cur.x, ot = fixed_centre ? ct : cur.t;
      for (int a = -G; a <= G; ++a)
        for (int b = -G; b <= G; ++b) {
          const Cand e = eval(std::clamp(ox + hx * a / G, xr.lo, xr.hi), std::clamp(ot + ht * b / G, 0.0, 1.0));
          if (e.d2 < cur.d2) cur = e;
        }
      hx *= 0.5, ht *= 0.5;
    }
    return cur;
  };
  for (size_t i = 0; i < starts.size(); ++i) {
    Cand cur = starts[i];
    // the target's own start first zooms about the target, then about the best point it found
    if (i + 1 == starts.size()) cur = zoom(cur, true);
    if (cur.d2 < 1e300) cur = zoom(cur, false);
    if (cur.d2 < best.d2) best = cur;
  }
  if (!verified_tilt(robot, best.p, phi))
    return Error{Error::Code::internal, "could not place a reachable nearest point"};
  return best.p;
}

bool service_area_nonempty(const Robot& r) {
  const XRange xr = x_extent(r);
  if (xr.lo >= xr.hi) return false;
  const int n = 48;
  for (int i = 0; i < n; ++i) {
    const double x = xr.lo + (xr.hi - xr.lo) * (i + 0.5) / n;
    const Interval w = rho2_extent(r, x);
    if (w.lo > w.hi) continue;
    for (int j = 0; j < n; ++j)
      if (!world_arcs(r, x, std::sqrt(w.lo + (w.hi - w.lo) * (j + 0.5) / n), std::nullopt).is_empty()) return true;
  }
  return false;
}

}  // namespace tripod
