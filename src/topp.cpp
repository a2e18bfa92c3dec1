#include "tripod/topp.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "tripod/analysis.hpp"
#include "tripod/dynamics.hpp"
#include "topp_lp.hpp"

namespace tripod {

using detail::kSegRows;
using detail::Row;
using detail::x_range;

namespace {

// the constraints at one grid point: forces affine in (u, x), speeds as a bound on x
struct Point {
  std::array<Row, 8> force{};
  std::array<Row, 4> speed{};  // the load-dependent speed limits, linearised conservatively
  int n_speed = 0;
  double x_max = 0;
  bool ok = true;
  Vec4 fa, fb, fc;  // F = fa u + fb x + fc
};

// a pass's working arrays, kept from pass to pass: x = sdot^2 at the grid points, u = sddot on the
// segments, every segment's rows (kSegRows k .. of seg, seg_n[k] of them) and the controllable sets
struct ToppPassData {
  std::vector<double> x, u;
  std::vector<Row> seg;
  std::vector<int> seg_n;
  std::vector<double> klo, khi;
  explicit ToppPassData(int N)
      : x(N + 1, 0.0), u(N, 0.0), seg(static_cast<size_t>(N) * kSegRows), seg_n(N), klo(N + 1), khi(N + 1) {}
};

// path geometry at each grid point: F = fa u + fb x + fc, and the force limits' rows
Outcome<void> topp_path_points(const Robot& r, const Lengths& l0, const Vec4& dl, double payload, int N, double Fmax,
                               std::vector<Point>& pts) {
  const double h = 1.0 / N;
  const double m = gripper_mass(r, payload);
  const Vec4 Mdiag(m, m, m, r.spec.m_A * r.spec.OA * r.spec.OA);
  for (int k = 0; k <= N; ++k) {
    Lengths l{};
    for (int i = 0; i < 4; ++i) l[i] = l0[i] + dl[i] * k * h;
    auto q = forward_kinematics(r, l);
    Point& p = pts[k];
    if (!q) return Error{Error::Code::not_reachable, "fastest: the link-space line leaves the assemblable lengths"};
    auto Ji = inverse_jacobian(r, *q);
    if (!Ji) return Error{Error::Code::singular, "fastest: the link-space line crosses a singular pose"};
    const Vec4 qs = *Ji * dl;                                                       // dq/ds
    const Vec4 qss = *Ji * (-length_accelerations(r, *q, qs, Vec4::Zero()));       // d2q/ds2 (l'' = 0)
    const Mat4 JiT = Ji->transpose();
    const Vec4 G(0, 0, m * r.spec.gravity, -r.spec.m_A * r.spec.gravity * r.spec.OA * std::sin(q->phi));
    p.fa = JiT * Mdiag.cwiseProduct(qs);
    p.fb = JiT * Mdiag.cwiseProduct(qss);
    p.fc = JiT * G;
    for (int i = 0; i < 4; ++i) {
      p.force[2 * i] = {p.fa[i], p.fb[i], Fmax - p.fc[i]};
      p.force[2 * i + 1] = {-p.fa[i], -p.fb[i], Fmax + p.fc[i]};
    }
    if (p.fc.cwiseAbs().maxCoeff() > Fmax)
      return Error{Error::Code::not_reachable, "fastest: the static forces exceed the actuators' limit along the path"};
  }
  return {};
}

// the unloaded speed's bound on x at every point (the same all along a straight link-space line), and
// the first pass's tangent points xbar there
void topp_speed_caps(const Vec4& dl, double v0, std::vector<Point>& pts, std::vector<double>& xbar) {
  const int N = static_cast<int>(pts.size()) - 1;
  for (int k = 0; k <= N; ++k) {
    double xm = 1e300;
    for (int i = 0; i < 4; ++i)
      if (std::abs(dl[i]) > 1e-15) xm = std::min(xm, (v0 / dl[i]) * (v0 / dl[i]));
    pts[k].x_max = xm;
    xbar[k] = xm;
  }
}

// the load-dependent speed limits at every point, linearised at xbar (the last pass's x)
void topp_speed_rows(const Vec4& dl, double v0, double kf, const std::vector<double>& xbar, std::vector<Point>& pts) {
  const int N = static_cast<int>(pts.size()) - 1;
  for (int k = 0; k <= N; ++k) {
    Point& p = pts[k];
    p.n_speed = 0;
    const double xb = std::max(xbar[k], 1e-6 * p.x_max), sq = std::sqrt(xb);
    for (int i = 0; i < 4; ++i) {
      if (std::abs(dl[i]) < 1e-15) continue;
      const double sg = dl[i] > 0 ? 1.0 : -1.0, g = std::abs(dl[i]);
      // g (x + xb) / (2 sq) + kf sg (fa u + fb x + fc) <= v0
      p.speed[p.n_speed++] = {kf * sg * p.fa[i], g / (2 * sq) + kf * sg * p.fb[i], v0 - g * sq / 2 - kf * sg * p.fc[i]};
    }
  }
}

// the limits on segment k's (u, x_k): at its start, and at its end with x_{k+1} = x_k + 2 h u
// (rows kSegRows k .. of seg, seg_n[k] of them; room left for the backward pass's four)
void topp_segment_rows(const std::vector<Point>& pts, double h, ToppPassData& w) {
  const int N = static_cast<int>(pts.size()) - 1;
  for (int k = 0; k < N; ++k) {
    Row* rows = &w.seg[static_cast<size_t>(k) * kSegRows];
    int nr = 0;
    for (int e = 0; e < 2; ++e) {
      const Point& p = pts[k + e];
      auto put = [&](const Row& row) { rows[nr++] = {row.a + e * 2 * h * row.b, row.b, row.c}; };
      for (const Row& row : p.force) put(row);
      for (int j = 0; j < p.n_speed; ++j) put(p.speed[j]);
    }
    w.seg_n[k] = nr;
  }
}

// backward: controllable sets [klo, khi]
Outcome<void> topp_backward_pass(const std::vector<Point>& pts, double h, ToppPassData& w) {
  const int N = static_cast<int>(pts.size()) - 1;
  w.klo[N] = w.khi[N] = 0;
  for (int k = N - 1; k >= 0; --k) {
    Row* rows = &w.seg[static_cast<size_t>(k) * kSegRows];
    int nr = w.seg_n[k];
    rows[nr] = {0, 1, pts[k].x_max};
    rows[nr + 1] = {0, -1, 0};
    rows[nr + 2] = {2 * h, 1, w.khi[k + 1]};
    rows[nr + 3] = {-2 * h, -1, -w.klo[k + 1]};
    if (!x_range(rows, nr + 4, w.klo[k], w.khi[k]))
      return Error{Error::Code::not_reachable, "fastest: no timing keeps the forces within their limits"};
  }
  if (w.klo[0] > 1e-12) return Error{Error::Code::not_reachable, "fastest: the move cannot start from rest"};
  return {};
}

// forward: the greatest acceleration that stays controllable and within the limits at k
void topp_forward_pass(double h, ToppPassData& w) {
  const int N = static_cast<int>(w.u.size());
  std::vector<double>& x = w.x;
  std::vector<double>& u = w.u;
  x[0] = 0;
  for (int k = 0; k < N; ++k) {
    double ulo = (w.klo[k + 1] - x[k]) / (2 * h), uhi = (w.khi[k + 1] - x[k]) / (2 * h);
    auto bound = [&](const Row& row) {
      if (std::abs(row.a) < 1e-15) return;
      const double b = (row.c - row.b * x[k]) / row.a;
      if (row.a > 0) uhi = std::min(uhi, b);
      else ulo = std::max(ulo, b);
    };
    const Row* rows = &w.seg[static_cast<size_t>(k) * kSegRows];
    for (int j = 0; j < w.seg_n[k]; ++j) bound(rows[j]);
    u[k] = uhi >= ulo ? uhi : 0.5 * (ulo + uhi);  // rounding: the nearest to feasible
    x[k + 1] = std::clamp(x[k] + 2 * h * u[k], w.klo[k + 1], w.khi[k + 1]);
    u[k] = (x[k + 1] - x[k]) / (2 * h);
  }
}

// the timing table of x and u on the grid; returns the duration
double topp_tabulate(const std::vector<double>& x, const std::vector<double>& u, double h, TabulatedTiming& tab) {
  const int N = static_cast<int>(u.size());
  double t = 0;
  for (int k = 0; k <= N; ++k) {
    tab.t.push_back(t);
    tab.s.push_back(k * h);
    tab.sd.push_back(std::sqrt(x[k]));
    if (k < N) {
      tab.sdd.push_back(u[k]);
      t += 2 * h / (std::sqrt(x[k]) + std::sqrt(x[k + 1]));
    }
  }
  return t;
}

// a lower bound of the duration: the speed limits alone (unmargined) at the timing's forces,
// trapezoidal in 1/sdot_max
double topp_speed_only_bound(const Robot& r, const Vec4& dl, const std::vector<Point>& pts, const std::vector<double>& x,
                             const std::vector<double>& u, double h) {
  const int N = static_cast<int>(u.size());
  std::vector<Vec4> Fl(N + 1), Fr(N + 1);
  for (int k = 0; k <= N; ++k) {
    Fl[k] = pts[k].fa * u[k > 0 ? k - 1 : 0] + pts[k].fb * x[k] + pts[k].fc;  // at the end of segment k-1
    Fr[k] = pts[k].fa * u[k < N ? k : N - 1] + pts[k].fb * x[k] + pts[k].fc;  // at the start of segment k
  }
  double lb = 0;
  for (int k = 0; k < N; ++k) {
    auto vmax = [&](int j) {
      double sm = 1e300;
      for (int i = 0; i < 4; ++i)
        if (std::abs(dl[i]) > 1e-15)
          sm = std::min(sm, std::max(speed_limit(r, Fl[j][i], dl[i]), speed_limit(r, Fr[j][i], dl[i])) / std::abs(dl[i]));
      return sm;
    };
    lb += 0.5 * h * (1 / vmax(k) + 1 / vmax(k + 1));
  }
  return lb;
}

}  // namespace

Outcome<ToppResult> fastest_timing(const Robot& r, const Lengths& l0, const Lengths& lk, double payload, int N,
                                   double margin) {
  Vec4 dl;
  for (int i = 0; i < 4; ++i) dl[i] = lk[i] - l0[i];
  if (dl.cwiseAbs().maxCoeff() < 1e-12) return Error{Error::Code::invalid_argument, "fastest: start and end are the same"};
  const double h = 1.0 / N;
  const double Fmax = r.spec.force_max * margin;
  std::vector<Point> pts(N + 1);
  if (auto made = topp_path_points(r, l0, dl, payload, N, Fmax, pts); !made) return made.error();
  ToppResult res;
  res.grid = N;
  res.T_lower_any = 0;
  for (int i = 0; i < 4; ++i) res.T_lower_any = std::max(res.T_lower_any, std::abs(dl[i]) / r.spec.speed_unloaded);
  // Speed limits. Rod i may run at v0 - k max(0, sigma_i F_i) (sigma_i its direction, k the fall per
  // newton), i.e. |dl_i| sqrt(x) <= v0 and |dl_i| sqrt(x) + k sigma_i F_i <= v0, F affine in (u, x).
  // sqrt(x) lies below its tangent at any xbar > 0, so replacing it by the tangent gives linear
  // constraints that are conservative everywhere and exact at x = xbar; each pass takes xbar from the
  // last, so every pass is feasible and the passes tighten towards the exact limit.
  const double v0 = margin * r.spec.speed_unloaded, vF = margin * r.spec.speed_full_load;
  const double kf = (v0 - vF) / r.spec.force_max;
  std::vector<double> xbar(N + 1, 0.0);
  topp_speed_caps(dl, v0, pts, xbar);
  ToppPassData w(N);
  std::vector<double> best_x, best_u;
  double best_T = 1e300;
  for (int pass = 1; pass <= 10; ++pass) {
    topp_speed_rows(dl, v0, kf, xbar, pts);
    topp_segment_rows(pts, h, w);
    if (auto held = topp_backward_pass(pts, h, w); !held) return held.error();
    topp_forward_pass(h, w);
    double T = 0;
    for (int k = 0; k < N; ++k) T += 2 * h / (std::sqrt(w.x[k]) + std::sqrt(w.x[k + 1]));
    res.passes = pass;
    const bool settled = std::abs(T - best_T) < 1e-9 * T;
    if (T < best_T) best_T = T, best_x = w.x, best_u = w.u;
    if (settled) break;
    xbar = w.x;
  }
  // the timing table and the bounds
  res.T = topp_tabulate(best_x, best_u, h, res.timing);
  res.T_lower_path = topp_speed_only_bound(r, dl, pts, best_x, best_u, h);
  return res;
}

}  // namespace tripod
