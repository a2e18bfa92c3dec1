#include "tripod/masses.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <cstdio>
#include <random>

#include <Eigen/Dense>

#include "tripod/certify.hpp"
#include "tripod/dynamics.hpp"
#include "tripod/limits.hpp"
#include "tripod/planner.hpp"

namespace tripod {

namespace {

using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Error invalid(const std::string& what) { return Error{Error::Code::invalid_argument, what}; }

// the robot with unit masses at one point and none at the other: eq. 3's forces are linear in them
Robot unit_masses(const Robot& r, double at_M, double at_A) {
  Robot u = r;
  u.spec.m = at_M, u.spec.m_A = at_A, u.spec.m_G = 0;
  return u;
}

// the forces per unit mass, with the two unit robots made once
struct Regressor {
  Robot at_M, at_A;
  explicit Regressor(const Robot& r) : at_M(unit_masses(r, 1, 0)), at_A(unit_masses(r, 0, 1)) {}
  Outcome<ForceRegressor> operator()(const Pose& q, const Vec4& qdd) const {
    auto fM = inverse_dynamics(at_M, q, qdd);
    if (!fM) return fM.error();
    auto fA = inverse_dynamics(at_A, q, qdd);
    if (!fA) return fA.error();
    return ForceRegressor{*fM, *fA};
  }
};

// the actuator's load-dependent speed, as the plant and the planner have it (docs/drives.md)
struct Drive {
  double v0 = 0, kF = 0, Fmax = 0;
  explicit Drive(const Robot& r)
      : v0(r.spec.speed_unloaded), kF((r.spec.speed_unloaded - r.spec.speed_full_load) / r.spec.force_max), Fmax(r.spec.force_max) {}
};

// the scaled information matrix's eigenvalues and condition number
void conditioning(const Mat2& info_scaled, double& eig_min, double& eig_max, double& cond) {
  const Eigen::SelfAdjointEigenSolver<Mat2> es(info_scaled);
  eig_min = std::max(0.0, es.eigenvalues()[0]), eig_max = std::max(0.0, es.eigenvalues()[1]);
  cond = eig_min > 0 && eig_min > 1e-14 * eig_max ? eig_max / eig_min : kInf;
}

// local quadratic fits of a sampled series x(t_k) over +-half samples: its value and first two
// derivatives at each sample (where the window is evenly spaced, by the fit's closed form: the
// Savitzky-Golay weights)
void smooth(const std::vector<double>& t, const std::vector<double>& x, int half, std::vector<double>& v, std::vector<double>& d1,
            std::vector<double>& d2) {
  const int n = static_cast<int>(t.size());
  v = x, d1.assign(n, 0), d2.assign(n, 0);
  double S2 = 0, S4 = 0;
  for (int j = -half; j <= half; ++j) S2 += double(j) * j, S4 += double(j) * j * j * j;
  const double N = 2 * half + 1;
  // the longest run of even spacing ending at each sample
  std::vector<int> even(n, 0);
  for (int k = 1; k < n; ++k) {
    const double h0 = t[k] - t[k - 1], h1 = k > 1 ? t[k - 1] - t[k - 2] : h0;
    even[k] = std::abs(h0 - h1) <= 1e-6 * h0 ? even[k - 1] + 1 : 1;
  }
  for (int k = 0; k < n; ++k) {
    const int a = std::max(0, k - half), b = std::min(n - 1, k + half);
    if (b - a == 2 * half && even[b] >= 2 * half) {
      const double h = (t[b] - t[a]) / (2 * half);
      double s0 = 0, s1 = 0, s2 = 0;
      for (int j = -half; j <= half; ++j) {
        const double y = x[k + j] - x[k];
        s0 += y, s1 += j * y, s2 += (double(j) * j - S2 / N) * y;
      }
      const double c2 = s2 / (S4 - S2 * S2 / N);
      v[k] = x[k] + s0 / N - c2 * S2 / N, d1[k] = s1 / (S2 * h), d2[k] = 2 * c2 / (h * h);
      continue;
    }
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d y = Eigen::Vector3d::Zero();
    for (int j = a; j <= b; ++j) {
      const double dt = t[j] - t[k];
      const Eigen::Vector3d p(1, dt, dt * dt);
      A += p * p.transpose(), y += p * (x[j] - x[k]);
    }
    if (!(std::abs(A.determinant()) > 1e-30)) continue;
    const Eigen::Vector3d c = A.ldlt().solve(y);
    v[k] = x[k] + c[0], d1[k] = c[1], d2[k] = 2 * c[2];
  }
}

// The rod's speed follows its target, u (v0 - k_F F_against), through a first-order lag tau
// (docs/drives.md). The target is known at the duty nodes (the duties as sampled) and taken linear
// between them; for such an input the lag has a closed form, and so has the length it gives over any
// interval. lag_run() runs the lag over a node series g (restarting settled on its input where
// a segment is missing) and returns the integral of its output from the first node to each node, and
// the output at each node.
struct LagRun {
  std::vector<double> Y, y;   // the integral from the series' start, the output, at each node
};
void lag_run(const std::vector<double>& x, const std::vector<char>& seg_ok, const std::vector<double>& g, double tau, LagRun& out) {
  const size_t n = x.size();
  out.Y.resize(n), out.y.resize(n);
  if (n) out.Y[0] = 0;
  double Y = 0, y = g.empty() ? 0 : g[0];
  out.y[0] = y;
  for (size_t j = 0; j + 1 < n; ++j) {
    if (!seg_ok[j]) {
      y = g[j + 1];  // a gap: the lag restarts settled on its input (rows near it are not used)
      out.Y[j + 1] = Y, out.y[j + 1] = y;
      continue;
    }
    const double D = x[j + 1] - x[j], m = (g[j + 1] - g[j]) / D, c = y - g[j] + tau * m, ex = std::exp(-D / tau);
    Y += g[j] * D + 0.5 * m * D * D - tau * m * D + c * tau * (1 - ex);
    y = g[j] + m * D - tau * m + c * ex;
    out.Y[j + 1] = Y, out.y[j + 1] = y;
  }
}
// the integral of the lag's output from the first node to time s, within segment j (x_j <= s <= x_j+1)
double lag_integral_at(const std::vector<double>& x, const std::vector<double>& g, const LagRun& r, double tau, size_t j, double s) {
  const double D = x[j + 1] - x[j], m = (g[j + 1] - g[j]) / D, c = r.y[j] - g[j] + tau * m, d = s - x[j];
  return r.Y[j] + g[j] * d + 0.5 * m * d * d - tau * m * d + c * tau * (1 - std::exp(-d / tau));
}

// one sample interval of one rod, [a, b] in the lengths' time (each sample's mean length is the rod's
// length_delay before the sample): the nodes' segments holding its ends, the length it gained
struct RodRow {
  double a = 0, b = 0, dl = 0;
  size_t ja = 0, jb = 0;
};

// one equation: a window of consecutive rows of one rod; windows of one block are consecutive and
// share their end samples (their lengths' noise)
struct Window {
  int rod = 0, block = 0;
  size_t first = 0, count = 0;   // rows[rod][first .. first + count)
};

// the parameters: the mass at M (m + m_G), the mass at A (m_A), the actuators' lag tau, and each rod's
// unloaded speed per unit duty v0_i (the duty-to-speed gain as the telemetry's duties give it)
constexpr int kP = 7;
enum { kM = 0, kA = 1, kTau = 2, kV0 = 3 };
using VecP = Eigen::Matrix<double, kP, 1>;
using MatP = Eigen::Matrix<double, kP, kP>;

struct Problem {
  const Drive* d = nullptr;
  std::vector<double> x;                 // the duty nodes' times
  std::vector<char> seg_ok;              // the segment from node j to j + 1 is there
  std::array<std::vector<double>, 4> u;  // duties at the nodes
  std::array<std::vector<Vec2>, 4> f;    // forces per unit mass at the nodes (per_M, per_A)
  std::array<std::vector<RodRow>, 4> rows;
  std::vector<Window> ws;

  bool lag_free = true;                  // the lag is estimated: its derivative is needed
  double gain[4] = {1, 1, 1, 1};         // each rod's sensor [m per count]: the noise's scale
  // the lag's integrals of the target's parts over each window, for the nodes' states (helped, opposed,
  // saturated) and the lag they were computed for: they are linear in the masses and the speeds
  // between changes of state, so a fit recomputes them only where a state changes
  struct Cache {
    double tau = -1;
    std::array<std::vector<char>, 4> state, next;
    std::vector<std::array<double, 4>> L, Lt;
    std::vector<char> against;
    // the parts at the nodes and their runs through the lag (kept, not to allocate them again)
    std::array<std::array<std::vector<double>, 4>, 4> g;
    std::array<std::array<LagRun, 4>, 4> run, run_t;
  };
  mutable Cache cache;

  void integrals(const VecP& th) const {
    const size_t n = x.size();
    const double tau = th[kTau], dtau = 1e-6;
    // the nodes' states at th
    auto& state = cache.next;
    for (int i = 0; i < 4; ++i) {
      state[i].resize(n);
      for (size_t j = 0; j < n; ++j) {
        const double uu = u[i][j], sg = uu > 0 ? 1 : uu < 0 ? -1 : 0;
        const double Fa = sg * (f[i][j][0] * th[kM] + f[i][j][1] * th[kA]);
        state[i][j] = Fa <= 0 ? 0 : Fa < d->Fmax ? 1 : 2;
      }
    }
    if (tau == cache.tau && state == cache.state) return;
    cache.tau = tau, std::swap(cache.state, cache.next);
    // the target's parts at the nodes, each through the lag: per unit v0 (the duty), the full-load
    // speed's loss where saturated, the loss per kg at M and at A where the load opposes the motion
    constexpr int kParts = 4;
    auto& g = cache.g;
    const auto& st = cache.state;
    for (int i = 0; i < 4; ++i) {
      for (auto& v : g[i]) v.assign(n, 0);
      for (size_t j = 0; j < n; ++j) {
        const double uu = u[i][j], sg = uu > 0 ? 1 : uu < 0 ? -1 : 0;
        g[i][0][j] = uu;
        if (st[i][j] == 2) g[i][1][j] = -d->kF * d->Fmax * uu;
        if (st[i][j] == 1) g[i][2][j] = -d->kF * uu * sg * f[i][j][0], g[i][3][j] = -d->kF * uu * sg * f[i][j][1];
      }
      for (int p = 0; p < kParts; ++p) {
        lag_run(x, seg_ok, g[i][p], tau, cache.run[i][p]);
        if (lag_free) lag_run(x, seg_ok, g[i][p], tau + dtau, cache.run_t[i][p]);
      }
    }
    cache.L.assign(ws.size(), {}), cache.Lt.assign(ws.size(), {}), cache.against.assign(ws.size(), 0);
    for (size_t w = 0; w < ws.size(); ++w) {
      const Window& win = ws[w];
      const int i = win.rod;
      const RodRow &r0 = rows[i][win.first], &r1 = rows[i][win.first + win.count - 1];
      for (int p = 0; p < kParts; ++p) {
        const auto &run = cache.run[i][p], &run_t = cache.run_t[i][p];
        cache.L[w][p] = lag_integral_at(x, g[i][p], run, tau, r1.jb, r1.b) - lag_integral_at(x, g[i][p], run, tau, r0.ja, r0.a);
        if (lag_free)
          cache.Lt[w][p] = lag_integral_at(x, g[i][p], run_t, tau + dtau, r1.jb, r1.b) - lag_integral_at(x, g[i][p], run_t, tau + dtau, r0.ja, r0.a);
      }
      for (size_t j = r0.ja; j <= r1.jb + 1 && j < n; ++j) cache.against[w] = cache.against[w] || st[i][j] != 0;
    }
  }

  // every window's residual (the length the model gives minus that measured) and its gradient; the
  // windows where the load opposed the motion somewhere
  void residuals(const VecP& th, std::vector<double>& e, std::vector<VecP>& J, std::vector<char>& against) const {
    integrals(th);
    e.assign(ws.size(), 0), J.assign(ws.size(), VecP::Zero());
    against = cache.against;
    const double dtau = 1e-6;
    for (size_t w = 0; w < ws.size(); ++w) {
      const int i = ws[w].rod;
      const auto &L = cache.L[w], &Lt = cache.Lt[w];
      double dl = 0;
      for (size_t k = ws[w].first; k < ws[w].first + ws[w].count; ++k) dl += rows[i][k].dl;
      const double v0 = th[kV0 + i];
      const double model = v0 * L[0] + L[1] + th[kM] * L[2] + th[kA] * L[3];
      e[w] = model - dl;
      J[w][kM] = L[2], J[w][kA] = L[3], J[w][kV0 + i] = L[0];
      if (lag_free) J[w][kTau] = (v0 * Lt[0] + Lt[1] + th[kM] * Lt[2] + th[kA] * Lt[3] - model) / dtau;
    }
  }
};

// Sigma x = b for a tridiagonal Sigma with constant diagonal a and off-diagonal c (Thomas' algorithm)
void tridiag_solve(double a, double c, std::vector<double>& b) {
  const size_t n = b.size();
  if (n == 0) return;
  std::vector<double> cp(n);
  double den = a;
  cp[0] = c / den;
  b[0] /= den;
  for (size_t k = 1; k < n; ++k) {
    den = a - c * cp[k - 1];
    cp[k] = c / den;
    b[k] = (b[k] - c * b[k - 1]) / den;
  }
  for (size_t k = n - 1; k-- > 0;) b[k] -= cp[k] * b[k + 1];
}

// priors: a parameter's value and standard deviation (0: none)
struct Prior {
  VecP mean = VecP::Zero(), sd = VecP::Zero();
};

struct Fit {
  VecP th = VecP::Zero();
  MatP info = MatP::Zero();     // J^T Sigma^-1 J at th, the priors included
  double noise_l[4] = {}, noise_w[4] = {}, rms[4] = {};
  int iterations = 0;
};

// Gauss-Newton on the windows of the rods in `use`, the parameters in `free` (the others held),
// weighted by each rod's noise: a window's error is the difference of the sampled lengths' noise at its
// two ends (shared with the next window: their covariance -s_l^2) and the duties' noise summed over it
// (s_w^2), both estimated from the residuals themselves
Fit gauss_newton(const Problem& P, const std::array<bool, 4>& use, const std::array<bool, kP>& free, VecP th, const Prior& prior) {
  Fit fit;
  double s_l2[4], s_w2[4];
  for (int i = 0; i < 4; ++i) s_l2[i] = 0, s_w2[i] = 1e-9;  // first pass: ordinary least squares
  const size_t n = P.ws.size();
  std::vector<double> e;
  std::vector<VecP> J;
  std::vector<char> against;
  auto normal = [&](MatP& N, VecP& g) {
    N.setZero(), g.setZero();
    for (size_t k0 = 0; k0 < n;) {
      size_t k1 = k0;
      while (k1 < n && P.ws[k1].rod == P.ws[k0].rod && P.ws[k1].block == P.ws[k0].block) ++k1;
      const int i = P.ws[k0].rod;
      if (use[i]) {
        const double a = s_w2[i] + 2 * s_l2[i], c = -s_l2[i];
        std::array<std::vector<double>, kP + 1> x;
        for (auto& v : x) v.resize(k1 - k0);
        for (size_t k = k0; k < k1; ++k) {
          for (int p = 0; p < kP; ++p) x[p][k - k0] = free[p] ? J[k][p] : 0.0;
          x[kP][k - k0] = e[k];
        }
        for (auto& v : x) tridiag_solve(a, c, v);
        for (size_t k = k0; k < k1; ++k)
          for (int p = 0; p < kP; ++p) {
            if (!free[p] || J[k][p] == 0) continue;
            for (int q = 0; q < kP; ++q) N(p, q) += J[k][p] * x[q][k - k0];
            g[p] += J[k][p] * x[kP][k - k0];
          }
      }
      k0 = k1;
    }
    N = 0.5 * (N + N.transpose());
    for (int p = 0; p < kP; ++p)
      if (free[p] && prior.sd[p] > 0) N(p, p) += 1 / (prior.sd[p] * prior.sd[p]), g[p] += (th[p] - prior.mean[p]) / (prior.sd[p] * prior.sd[p]);
  };
  for (int it = 0; it < 40; ++it) {
    fit.iterations = it + 1;
    P.residuals(th, e, J, against);
    MatP N;
    VecP g;
    normal(N, g);
    // the step, over the parameters free and with information (the others stay where they are)
    std::array<int, kP> idx{};
    int m = 0;
    for (int p = 0; p < kP; ++p)
      if (free[p] && N(p, p) > 0) idx[m++] = p;
    VecP step = VecP::Zero();
    if (m > 0) {
      Eigen::MatrixXd Nm(m, m);
      Eigen::VectorXd gm(m);
      for (int a = 0; a < m; ++a) {
        gm[a] = g[idx[a]];
        for (int b = 0; b < m; ++b) Nm(a, b) = N(idx[a], idx[b]);
      }
      const Eigen::VectorXd sm = Nm.ldlt().solve(gm);
      for (int a = 0; a < m; ++a) step[idx[a]] = -sm[a];
    }
    if (!step.allFinite()) step.setZero();
    step[kTau] = std::clamp(step[kTau], -0.5 * th[kTau], 0.5 * th[kTau]);  // the lag stays positive
    th += step;
    // the noise's two parts from the residuals at the new estimate: lag 0 and lag 1 within blocks
    P.residuals(th, e, J, against);
    double r2[4] = {}, r1[4] = {};
    int n2[4] = {}, n1[4] = {};
    for (size_t k = 0; k < n; ++k) {
      const int i = P.ws[k].rod;
      r2[i] += e[k] * e[k], ++n2[i];
      if (k > 0 && P.ws[k - 1].rod == i && P.ws[k - 1].block == P.ws[k].block) r1[i] += e[k] * e[k - 1], ++n1[i];
    }
    // pooled over the rods: a reading's noise in counts is taken alike for every rod, so both parts
    // scale with the square of each rod's metres per count (a short move's few windows would give
    // each rod's own noise too loosely)
    double c0 = 0, c1 = 0;
    int m0 = 0, m1 = 0;
    for (int i = 0; i < 4; ++i) {
      if (!use[i] || n2[i] == 0) continue;
      const double g2 = P.gain[i] * P.gain[i];
      c0 += r2[i] / g2, m0 += n2[i], c1 += r1[i] / g2, m1 += n1[i];
      fit.rms[i] = std::sqrt(r2[i] / n2[i]);
    }
    if (m0 > 0) {
      const double g0 = c0 / m0, g1 = m1 ? c1 / m1 : 0;
      const double cl = std::max(0.0, -g1), cw = std::max(g0 - 2 * cl, 0.02 * g0);
      for (int i = 0; i < 4; ++i) {
        const double g2 = P.gain[i] * P.gain[i];
        s_l2[i] = cl * g2, s_w2[i] = cw > 0 ? cw * g2 : 1e-30;
        fit.noise_l[i] = use[i] ? std::sqrt(s_l2[i]) : 0, fit.noise_w[i] = use[i] ? std::sqrt(s_w2[i]) : 0;
      }
    }
    bool settled = it >= 2;
    for (int p = 0; p < kP; ++p) settled = settled && std::abs(step[p]) <= 1e-7 * (std::abs(th[p]) + (p == kTau ? 0.01 : 1));
    if (settled) break;
  }
  // the information at the estimate, with the noise as estimated there
  P.residuals(th, e, J, against);
  VecP g;
  normal(fit.info, g);
  fit.th = th;
  return fit;
}

// the covariance of the free parameters (each marginalised over the others), from the information
// matrix, computed on the parameters scaled by `scale` so that the test for a singular matrix does not
// depend on their units; false where it is singular
bool marginal_covariance(const MatP& info, const std::array<bool, kP>& free, const VecP& scale, MatP& C) {
  std::array<int, kP> idx{};
  int m = 0;
  for (int p = 0; p < kP; ++p)
    if (free[p]) idx[m++] = p;
  if (m == 0) return false;
  Eigen::MatrixXd N(m, m);
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b) N(a, b) = info(idx[a], idx[b]) * scale[idx[a]] * scale[idx[b]];
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(N);
  if (!(es.eigenvalues()[0] > 1e-12 * es.eigenvalues()[m - 1])) return false;
  const Eigen::MatrixXd Ci = N.inverse();
  C = MatP::Constant(kNaN);
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b) C(idx[a], idx[b]) = Ci(a, b) * scale[idx[a]] * scale[idx[b]];
  return true;
}

}  // namespace

Outcome<ForceRegressor> force_regressor(const Robot& r, const Pose& q, const Vec4& qdd) { return Regressor(r)(q, qdd); }

namespace {

// the options' ranges and the samples' values: finite, lengths positive, duties in [-1, 1], times
// increasing over at least 3 s
Outcome<void> check_mass_input(const std::vector<DriveSample>& s, const MassOptions& o, double length_delay, double duty_delay) {
  if (!(o.lag > 0 && o.lag < 1) || !(o.lag_sd >= 0 && o.lag_sd < 1) || !(o.speed_sd >= 0 && o.speed_sd < 1) ||
      !(std::abs(length_delay) < 1) || !(std::abs(duty_delay) < 1) || o.window < 1 || o.window > 10000 ||
      !(o.min_duty >= 0 && o.min_duty < 1) || !(o.z > 0 && o.z < 10) || !(o.max_relative_error > 0 && o.max_relative_error <= 1) ||
      !(o.model_error_M >= 0 && o.model_error_M < 1) || !(o.model_error_A >= 0 && o.model_error_A < 1) || o.min_windows < 1 ||
      o.min_windows > 100000)
    return invalid("mass options out of range");
  if (s.size() < 2) return invalid("too few samples: the masses need at least 3 s of a move's telemetry");
  for (size_t k = 0; k < s.size(); ++k) {
    const DriveSample& x = s[k];
    if (!std::isfinite(x.t) || !x.duty.allFinite()) return invalid("a sample's time or duty is not finite");
    for (int i = 0; i < 4; ++i) {
      if (!std::isfinite(x.l[i]) || x.l[i] <= 0) return invalid("a sample's length is not finite and positive");
      if (std::abs(x.duty[i]) > 1) return invalid("a sample's duty is outside [-1, 1]");
    }
    if (k > 0 && !(x.t > s[k - 1].t)) return invalid("the samples' times do not increase");
  }
  if (s.back().t - s.front().t < 3) return invalid("too few samples: the masses need at least 3 s of a move's telemetry");
  return {};
}

// the samples' times, the intervals between them and the median interval
struct SampleClock {
  std::vector<double> t, h;
  double h_med = 0;
  explicit SampleClock(const std::vector<DriveSample>& s) : t(s.size()), h(s.size() - 1) {
    const size_t n = s.size();
    for (size_t k = 0; k < n; ++k) t[k] = s[k].t;
    for (size_t k = 1; k < n; ++k) h[k - 1] = t[k] - t[k - 1];
    std::vector<double> hs = h;
    std::nth_element(hs.begin(), hs.begin() + long(hs.size() / 2), hs.end());
    h_med = hs[hs.size() / 2];
  }
};

// each sample's pose, rates and accelerations (local quadratic fits over +-0.25 s), and the forces
// per unit mass there (reg[k], where have[k]); returns the samples with a pose
// (from the references where the samples have them: the rods follow them within millimetres, and
// they carry no noise of the readings, which would otherwise enter the forces' dynamic part and the
// lengths they are compared with alike)
int sample_forces(const Robot& r, const std::vector<DriveSample>& s, const SampleClock& clock, std::vector<ForceRegressor>& reg,
                  std::vector<char>& have) {
  const size_t n = s.size();
  const std::vector<double>& t = clock.t;
  bool refs = true;
  for (const DriveSample& x : s) refs = refs && x.reference[0] > 0 && x.reference[1] > 0 && x.reference[2] > 0 && x.reference[3] > 0;
  const int half = std::max(2, static_cast<int>(std::lround((refs ? 0.1 : 0.25) / clock.h_med)));
  std::array<std::vector<double>, 4> ld, ldd;
  for (int i = 0; i < 4; ++i) {
    std::vector<double> x(n), v;
    for (size_t k = 0; k < n; ++k) x[k] = refs ? s[k].reference[i] : s[k].l[i];
    smooth(t, x, half, v, ld[i], ldd[i]);
  }
  const Regressor regressor(r);
  reg.assign(n, ForceRegressor{});
  have.assign(n, 0);
  int n_pose = 0;
  for (size_t k = 0; k < n; ++k) {
    auto q = forward_kinematics(r, s[k].l);
    if (!q) continue;
    const LinkFrame fr = link_frame(r, *q);
    const Vec4 ldk(ld[0][k], ld[1][k], ld[2][k], ld[3][k]), lddk(ldd[0][k], ldd[1][k], ldd[2][k], ldd[3][k]);
    const auto qd = pose_rates(fr, ldk);
    if (!qd) continue;
    const auto qdd_k = pose_rates(fr, lddk - velocity_terms(fr, *qd));
    if (!qdd_k) continue;
    const Vec4& qdd = *qdd_k;
    auto f = regressor(*q, qdd);
    if (!f) continue;
    reg[k] = *f, have[k] = 1, ++n_pose;
  }
  return n_pose;
}

// the duty nodes: each sample's duty at its time plus duty_delay; the forces there from the poses (at
// each sample's time less length_delay), linear between them
void duty_nodes(const std::vector<DriveSample>& s, const SampleClock& clock, const std::vector<ForceRegressor>& reg,
                const std::vector<char>& have, double duty_delay, double length_delay, Problem& P) {
  const size_t n = s.size();
  const std::vector<double>& t = clock.t;
  const double h_med = clock.h_med;
  P.x.resize(n), P.seg_ok.assign(n, 0);
  for (size_t k = 0; k < n; ++k) P.x[k] = t[k] + duty_delay;
  std::vector<char> node_ok(n, 0);
  for (int i = 0; i < 4; ++i) P.u[i].resize(n), P.f[i].assign(n, Vec2::Zero());
  const double shift = duty_delay + length_delay;  // from a sample's pose to its duty node
  for (size_t k = 0; k < n; ++k) {
    const double tp = t[k] + shift;
    const size_t j = std::clamp<size_t>(size_t(std::upper_bound(t.begin(), t.end(), tp) - t.begin()), 1, n - 1);
    const double w = std::clamp((tp - t[j - 1]) / (t[j] - t[j - 1]), 0.0, 1.0);
    node_ok[k] = have[j - 1] && have[j] && t[j] - t[j - 1] <= 1.5 * h_med;
    for (int i = 0; i < 4; ++i) {
      P.u[i][k] = s[k].duty[i];
      if (node_ok[k])
        P.f[i][k] = Vec2((1 - w) * reg[j - 1].per_M[i] + w * reg[j].per_M[i], (1 - w) * reg[j - 1].per_A[i] + w * reg[j].per_A[i]);
    }
  }
  for (size_t k = 0; k + 1 < n; ++k) P.seg_ok[k] = clock.h[k] <= 1.5 * h_med && node_ok[k] && node_ok[k + 1];
}

// the rows, and the windows: consecutive rows where the rod was driven, and the lag settled since the
// last gap (five and a half lags, at the longest the prior allows)
void rows_and_windows(const std::vector<DriveSample>& s, const SampleClock& clock, double length_delay, const MassOptions& o, Problem& P) {
  const size_t n = s.size();
  const std::vector<double>& t = clock.t;
  const double settle = 5.5 * (o.lag + 5 * o.lag_sd);
  for (int i = 0; i < 4; ++i) {
    auto& rows = P.rows[i];
    const std::vector<double>& raw = P.u[i];
    int block = 0;
    size_t run_start = 0;
    double sum_u = 0, since = P.x[0];  // the last gap's end
    for (size_t k = 1; k < n; ++k) {
      RodRow row;
      row.a = t[k - 1] - length_delay, row.b = t[k] - length_delay, row.dl = s[k].l[i] - s[k - 1].l[i];
      // the segments of nodes holding the row's ends
      const auto seg = [&](double v, size_t& j) {
        if (v < P.x.front() || v >= P.x.back()) return false;
        j = size_t(std::upper_bound(P.x.begin(), P.x.end(), v) - P.x.begin()) - 1;
        return true;
      };
      bool good = clock.h[k - 1] <= 1.5 * clock.h_med && seg(row.a, row.ja) && seg(row.b, row.jb);
      for (size_t j = row.ja; good && j <= row.jb; ++j) good = P.seg_ok[j];
      if (good && row.ja > 0 && !P.seg_ok[row.ja - 1]) since = std::max(since, P.x[row.ja]);
      if (!good) since = row.b;
      good = good && row.a >= since + settle;
      rows.push_back(row);
      if (!good) {
        ++block, run_start = rows.size(), sum_u = 0;
        continue;
      }
      sum_u += 0.5 * (std::abs(raw[k - 1]) + std::abs(raw[k]));
      if (rows.size() - run_start == size_t(o.window)) {
        if (sum_u / o.window >= o.min_duty) P.ws.push_back({i, block, run_start, size_t(o.window)});
        else ++block;  // a window left out breaks the chain of shared ends
        run_start = rows.size(), sum_u = 0;
      }
    }
  }
}

// the windows per rod, counted as the load opposed or helped the motion at th0, and the rods driven
// both ways in at least min_windows windows each
std::array<bool, 4> rods_driven_both_ways(const Problem& P, const VecP& th0, const MassOptions& o, MassEstimate& est) {
  std::vector<double> e;
  std::vector<VecP> J;
  std::vector<char> against;
  P.residuals(th0, e, J, against);
  for (size_t w = 0; w < P.ws.size(); ++w) {
    const int i = P.ws[w].rod;
    ++est.windows[i];
    (against[w] ? est.informative[i] : est.helped[i]) += 1;
  }
  std::array<bool, 4> use{};
  for (int i = 0; i < 4; ++i) use[i] = est.informative[i] >= o.min_windows && est.helped[i] >= o.min_windows;
  return use;
}

// a mass's value, its standard error with the model's own error, and its interval; or why not
void set_mass_value(MassValue& m, double v, double sd_fit, double sc, double rel, const char* name, const MassOptions& o) {
  // the model's own error, relative to the mass (the robot file's where the estimate is not positive)
  const double sd = std::hypot(sd_fit, rel * (v > 0 ? v : sc));
  m.value = v, m.stddev = sd, m.stddev_fit = sd_fit, m.lo = v - o.z * sd, m.hi = v + o.z * sd;
  m.observable = std::isfinite(sd) && sd <= o.max_relative_error * sc;
  if (!m.observable) {
    char b[200];
    if (std::isfinite(sd))
      std::snprintf(b, sizeof b, "its standard error, %.3g kg, is above %.0f %% of the robot file's %s", sd, 100 * o.max_relative_error, name);
    else
      std::snprintf(b, sizeof b, "the move gives no information on it");
    m.why = b;
    m.value = m.stddev = m.stddev_fit = m.lo = m.hi = kNaN;
  }
}

void mark_not_driven(MassValue& m, const char* rods, const MassOptions& o) {
  m.observable = false;
  m.value = m.stddev = m.stddev_fit = m.lo = m.hi = kNaN;
  m.why = std::string("no rod of ") + rods + " was driven both against its load and with it (at least " + std::to_string(o.min_windows) +
          " windows of " + std::to_string(o.window) + " samples each way): a rod driven one way cannot tell the load's loss of speed from an error of its speed per duty";
}

// the fit's work shared by the mass fits: the problem, the start, the priors, the scales, the
// parameters free and the rods used
struct MassFitSetup {
  const Problem& P;
  const MassOptions& o;
  VecP th0, scale;
  Prior prior;
  std::array<bool, kP> all{};
  std::array<bool, 4> use{};
  double scale_M = 0, scale_A = 0;
};

// the lag, the speeds and the noise as a fit found them
void take_nuisance(MassEstimate& est, const MassFitSetup& F, const Fit& fit, const MatP& Cf, bool ok) {
  est.lag = fit.th[kTau], est.lag_stddev = F.all[kTau] && ok ? std::sqrt(Cf(kTau, kTau)) : 0;
  for (int i = 0; i < 4; ++i) est.speed[i] = fit.th[kV0 + i], est.speed_stddev[i] = F.all[kV0 + i] && ok ? std::sqrt(Cf(kV0 + i, kV0 + i)) : 0;
  for (int i = 0; i < 4; ++i)
    if (F.use[i]) est.noise_length[i] = fit.noise_l[i], est.noise_window[i] = fit.noise_w[i], est.rms[i] = fit.rms[i];
  est.iterations = std::max(est.iterations, fit.iterations);
}

// both masses, where link 4 and a rod of links 1-3 can tell them
void fit_both_masses(const MassFitSetup& F, MassEstimate& est) {
  const Fit joint = gauss_newton(F.P, F.use, F.all, F.th0, F.prior);
  MatP C;
  const bool full = marginal_covariance(joint.info, F.all, F.scale, C);
  if (full) {
    // the masses' information (the lag and the speeds marginalised), scaled by the robot file's values
    const Mat2 D = Vec2(F.scale_M, F.scale_A).asDiagonal();
    conditioning(D * Mat2(C.topLeftCorner<2, 2>()).inverse() * D, est.eig_min, est.eig_max, est.condition);
  }
  set_mass_value(est.gripper, joint.th[kM], full ? std::sqrt(C(kM, kM)) : kInf, F.scale_M, F.o.model_error_M, "m + m_G", F.o);
  set_mass_value(est.base, joint.th[kA], full ? std::sqrt(C(kA, kA)) : kInf, F.scale_A, F.o.model_error_A, "m_A", F.o);
  take_nuisance(est, F, joint, C, full);
  if (est.gripper.observable && est.base.observable) est.correlation = C(kM, kA) / (est.gripper.stddev * est.base.stddev);
}

// the mass at M from links 1-3 alone, where m_A does not enter (so that no assumed m_A leaks into it)
void fit_mass_at_M_alone(const MassFitSetup& F, MassEstimate& est) {
  std::array<bool, 4> u13 = F.use;
  u13[3] = false;
  std::array<bool, kP> fr = F.all;
  fr[kA] = false, fr[kV0 + 3] = false;
  const Fit fit = gauss_newton(F.P, u13, fr, F.th0, F.prior);
  MatP C13;
  const bool ok = marginal_covariance(fit.info, fr, F.scale, C13);
  set_mass_value(est.gripper, fit.th[kM], ok ? std::sqrt(C13(kM, kM)) : kInf, F.scale_M, F.o.model_error_M, "m + m_G", F.o);
  take_nuisance(est, F, fit, C13, ok);
  est.correlation = 0, est.condition = kInf, est.eig_min = 0;
  est.eig_max = ok ? F.scale_M * F.scale_M / C13(kM, kM) : 0;
  if (est.gripper.observable) est.base.why += " (the mass at M is from links 1-3 alone, where m_A does not enter)";
}

}  // namespace

Outcome<MassEstimate> estimate_masses(const Robot& r, const std::vector<DriveSample>& s, const MassOptions& o) {
  // the input
  const double rate = r.spec.dcu.rate_hz;
  const double length_delay = o.length_delay.value_or(0.5 * (r.spec.dcu.telemetry_period - 1 / rate));
  const double duty_delay = o.duty_delay.value_or(0.5 / rate);
  if (auto checked = check_mass_input(s, o, length_delay, duty_delay); !checked) return checked.error();
  const Drive d(r);
  Problem P;
  P.d = &d;
  for (int i = 0; i < 4; ++i) P.gain[i] = r.spec.sensor[i].gain;
  const SampleClock clock(s);
  // the forces per unit mass at the samples, the duty nodes, the rows and their windows
  std::vector<ForceRegressor> reg;
  std::vector<char> have;
  const int n_pose = sample_forces(r, s, clock, reg, have);
  if (n_pose == 0) return Error{Error::Code::not_assemblable, "no sample's lengths give a pose of this robot"};
  duty_nodes(s, clock, reg, have, duty_delay, length_delay, P);
  rows_and_windows(s, clock, length_delay, o, P);
  // the rods that can tell the load's loss of speed from an error of their speed per unit duty: those
  // driven both against their load and with it (at the robot file's masses). One driven one way only
  // cannot: a duty sampled 0.1 % high (the telemetry samples it at one phase of the 5 ms knots: near a
  // move's ends it is that far off) reads as 1 % more load
  MassFitSetup F{P, o, {}, {}, {}, {}, {}, r.spec.m + r.spec.m_G, r.spec.m_A};
  F.th0 << F.scale_M, F.scale_A, o.lag, d.v0, d.v0, d.v0, d.v0;
  MassEstimate est;
  est.samples = n_pose;
  P.lag_free = o.lag_sd > 0;
  F.use = rods_driven_both_ways(P, F.th0, o, est);
  F.prior.mean = F.th0;
  F.prior.sd[kTau] = o.lag_sd;
  for (int i = 0; i < 4; ++i) F.prior.sd[kV0 + i] = o.speed_sd * d.v0;
  F.scale << F.scale_M, F.scale_A, o.lag_sd > 0 ? o.lag_sd : o.lag, d.v0, d.v0, d.v0, d.v0;
  F.all = {true, true, o.lag_sd > 0, false, false, false, false};
  for (int i = 0; i < 4; ++i) F.all[kV0 + i] = o.speed_sd > 0 && F.use[i];
  est.lag = o.lag;
  for (double& v : est.speed) v = d.v0;
  const bool m13 = F.use[0] || F.use[1] || F.use[2];
  est.condition = kInf;
  if (F.use[3] && m13) {
    fit_both_masses(F, est);
  } else if (F.use[3]) {
    mark_not_driven(est.gripper, "links 1-3", o);
    est.base.observable = false, est.base.value = est.base.stddev = est.base.stddev_fit = est.base.lo = est.base.hi = kNaN;
    est.base.why = "link 4 carries it with the mass at M, which no rod of links 1-3 was driven both ways to fix";
  } else {
    mark_not_driven(est.base, "link 4", o);
  }
  if (!est.base.observable && m13) {
    fit_mass_at_M_alone(F, est);
  } else if (!m13) {
    mark_not_driven(est.gripper, "links 1-3", o);
  }
  for (int i = 0; i < 4; ++i) est.used[i] = F.use[i];
  est.payload = est.gripper;
  if (est.payload.observable) est.payload.value -= r.spec.m, est.payload.lo -= r.spec.m, est.payload.hi -= r.spec.m;
  return est;
}

namespace {

// a sampled duty's noise, as a length over one telemetry period: v0 h (kp e / v0), e a reading's noise
Vec4 duty_noise(const Robot& r, double noise_counts) {
  Vec4 s;
  for (int i = 0; i < 4; ++i) s[i] = r.spec.dcu.telemetry_period * r.spec.dcu.kp * noise_counts * r.spec.sensor[i].gain;
  return s;
}

// the information on (m + m_G, m_A) a planned move gives, rod by rod, and how long each rod is driven
// against its load and with it (a rod counts only where it is both: MassOptions::min_windows)
struct Information {
  std::array<Mat2, 4> rod{Mat2::Zero(), Mat2::Zero(), Mat2::Zero(), Mat2::Zero()};
  double against[4] = {}, helped[4] = {};  // [s]
  // one sample of rates ld at forces per unit mass f: the duty each rate needs under its load, and its
  // deficit's sensitivity over the sample interval h, against the duty's noise sigma there
  void add(const Drive& d, const Vec4& ld, const ForceRegressor& f, const Vec2& th, const Vec4& sigma, double h, double min_duty) {
    for (int i = 0; i < 4; ++i) {
      const double sg = ld[i] > 0 ? 1 : ld[i] < 0 ? -1 : 0;
      const Vec2 fi(f.per_M[i], f.per_A[i]);
      const double F = sg * fi.dot(th);
      const double u = std::min(1.0, std::abs(ld[i]) / (d.v0 - d.kF * std::clamp(F, 0.0, d.Fmax)));
      if (u < min_duty) continue;
      if (F <= 0) {
        helped[i] += h;
        continue;
      }
      against[i] += h;
      if (F >= d.Fmax) continue;
      const Vec2 phi = d.kF * u * h * sg * fi / sigma[i];
      rod[i] += phi * phi.transpose();
    }
  }
  Information& operator*=(double k) {
    for (auto& m : rod) m *= k;
    for (int i = 0; i < 4; ++i) against[i] *= k, helped[i] *= k;
    return *this;
  }
  Information& operator+=(const Information& o) {
    for (int i = 0; i < 4; ++i) rod[i] += o.rod[i], against[i] += o.against[i], helped[i] += o.helped[i];
    return *this;
  }
  Mat2 total(double min_driven) const {
    Mat2 m = Mat2::Zero();
    for (int i = 0; i < 4; ++i)
      if (against[i] >= min_driven && helped[i] >= min_driven) m += rod[i];
    return m;
  }
};

MassPrediction finish_prediction(const Robot& r, const Mat2& info, double max_rel) {
  MassPrediction p;
  const double sM = r.spec.m + r.spec.m_G, sA = r.spec.m_A;
  const Mat2 D = Vec2(sM, sA).asDiagonal();
  conditioning(D * info * D, p.eig_min, p.eig_max, p.condition);
  if (std::isfinite(p.condition)) {
    const Mat2 C = info.inverse();
    p.stddev_M = std::sqrt(C(0, 0)), p.stddev_A = std::sqrt(C(1, 1));
  } else {
    p.stddev_M = info(0, 0) > 0 && info(1, 1) == 0 ? 1 / std::sqrt(info(0, 0)) : kInf;
    p.stddev_A = kInf;
  }
  p.observable_M = p.stddev_M <= max_rel * sM;
  p.observable_A = p.stddev_A <= max_rel * sA;
  return p;
}

}  // namespace

MassPrediction predict_masses(const Robot& r, const Trajectory& tr, const PredictionOptions& o) {
  const Drive d(r);
  const Regressor regressor(r);
  const Vec4 sigma = duty_noise(r, o.noise_counts);
  const double dt = r.spec.dcu.telemetry_period;
  const Vec2 th(r.spec.m + r.spec.m_G, r.spec.m_A);
  Information info;
  const double T = tr.duration();
  for (double t = 0.5 * dt; t < T; t += dt) {
    const MotionState ms = tr.at(t);
    if (!ms.ok) continue;
    auto f = regressor(ms.q, ms.qdd);
    if (!f) continue;
    info.add(d, Vec4(ms.ld[0], ms.ld[1], ms.ld[2], ms.ld[3]), *f, th, sigma, dt, o.min_duty);
  }
  return finish_prediction(r, info.total(o.min_driven), o.max_relative_error);
}

namespace {

Outcome<void> check_design_options(const MassDesignOptions& o) {
  const bool finite = std::isfinite(o.payload_min) && std::isfinite(o.payload_max) && std::isfinite(o.m_A_min) && std::isfinite(o.m_A_max);
  if (!finite || o.payload_min < 0 || o.payload_max < o.payload_min || o.m_A_min < 0 || o.m_A_max < o.m_A_min)
    return invalid("design: the mass ranges must be finite, >= 0 and not inverted");
  if (o.candidates < 4 || o.candidates > 10000 || !(o.margin >= 0 && o.margin < 0.1) || !(o.T_factor >= 1 && o.T_factor <= 10) ||
      !(o.target_relative_error > 0 && o.target_relative_error < 1) || o.max_cycles < 1 || o.max_cycles > 1000)
    return invalid("design: candidates in [4, 1e4], margin in [0, 0.1) m, T_factor in [1, 10], a target in (0, 1), cycles in [1, 1000]");
  return {};
}

// a corner of the mass box: the robot with its m_A, and the payload
struct BoxCorner {
  Robot r;
  double payload;
};
// a candidate end of the cycle
struct CandidateEnd {
  Lengths l;
  Pose q;
};
// a pair of ends, scored by its quick look (the smaller the better)
struct CandidatePair {
  double score;
  int a, b;
};

// what the design's steps share: the robot, the robot the ends are drawn in (the ranges pulled in by
// the margin), the box's corners, the drives, the duties' noise and the information's pieces
struct MassDesignContext {
  const Robot& r;
  const Robot& inner;
  const std::vector<BoxCorner>& corners;
  const MassDesignOptions& o;
  Drive d;
  Vec4 sigma;
  double dt;
  Vec2 th;
  Regressor regressor;
  double sM, sA;  // the masses the score is relative to
  MassDesignContext(const Robot& r_, const Robot& inner_, const std::vector<BoxCorner>& corners_, const MassDesignOptions& o_)
      : r(r_), inner(inner_), corners(corners_), o(o_), d(r_), sigma(duty_noise(r_, o_.prediction.noise_counts)),
        dt(r_.spec.dcu.telemetry_period), th(r_.spec.m + r_.spec.m_G, r_.spec.m_A), regressor(r_),
        sM(o_.payload_min > 0 ? o_.payload_min : th[0]), sA(o_.m_A_max > 0 && o_.m_A_min > 0 ? o_.m_A_min : th[1]) {}
  // the larger of the two predicted relative standard errors
  double score_of(const MassPrediction& p) const { return std::max(p.stddev_M / sM, p.stddev_A / sA); }
};

// the corners of the mass box (the forces and speed limits are linear in the masses)
Outcome<std::vector<BoxCorner>> mass_box_corners(const Robot& r, const Robot& inner, const MassDesignOptions& o) {
  std::vector<BoxCorner> corners;
  const bool box_A = o.m_A_max > 0;
  for (double mA : {box_A ? o.m_A_min : r.spec.m_A, box_A ? o.m_A_max : r.spec.m_A})
    for (double mG : {o.payload_min, o.payload_max}) {
      RobotSpec cs = inner.spec;
      cs.m_A = mA;
      auto cr = make_robot(cs);
      if (!cr) return invalid("design: m_A must be > 0");
      corners.push_back({*cr, mG});
    }
  return corners;
}

// candidate ends: lengths drawn (seeded) within the ranges, within every limit, holding every mass of
// the box at rest within 90 % of the force limit (the rest for the dynamics); ss: the inner robot's spec
std::vector<CandidateEnd> draw_candidate_ends(const MassDesignContext& c, const RobotSpec& ss) {
  std::mt19937_64 rng(c.o.seed);
  std::vector<CandidateEnd> ends;
  for (int tries = 0; static_cast<int>(ends.size()) < c.o.candidates && tries < 200 * c.o.candidates; ++tries) {
    Lengths l;
    for (int i = 0; i < 4; ++i) l[i] = std::uniform_real_distribution<double>(ss.length[i].min, ss.length[i].max)(rng);
    auto q = forward_kinematics(c.inner, l);
    if (!q || !check_limits(c.inner, *q, l).empty()) continue;
    bool holds = true;
    for (const BoxCorner& k : c.corners) {
      auto F = inverse_dynamics(k.r, *q, Vec4::Zero(), k.payload);
      holds = holds && F && F->cwiseAbs().maxCoeff() <= 0.9 * c.r.spec.force_max;
    }
    if (holds) ends.push_back({l, *q});
  }
  return ends;
}

// a quick look at every pair, both ways: 16 points of the link-space line, static forces, at the
// duration the farthest rod's unloaded speed allows. The score: the larger of the two predicted
// relative standard errors of one cycle at the box's lightest masses (the payload's, where the box
// has one, and m_A's), the hardest case the move must serve; sorted, the best first
std::vector<CandidatePair> score_candidate_pairs(const MassDesignContext& c, const std::vector<CandidateEnd>& ends) {
  std::vector<CandidatePair> pairs;
  constexpr int kPoints = 16;
  for (int a = 0; a < static_cast<int>(ends.size()); ++a)
    for (int b = a + 1; b < static_cast<int>(ends.size()); ++b) {
      Vec4 dl;
      for (int i = 0; i < 4; ++i) dl[i] = ends[b].l[i] - ends[a].l[i];
      const double T = 2 * dl.cwiseAbs().maxCoeff() / c.d.v0;  // eq. 5's peak rate 2 |dl| / T
      if (!(T > 0)) continue;
      Information info;
      bool ok = true;
      for (int k = 0; k < kPoints && ok; ++k) {
        const Timing tm = sine_timing((k + 0.5) / kPoints);
        Lengths l;
        for (int i = 0; i < 4; ++i) l[i] = ends[a].l[i] + tm.s * dl[i];
        auto q = forward_kinematics(c.inner, l);
        auto f = q ? c.regressor(*q, Vec4::Zero()) : Outcome<ForceRegressor>(q.error());
        if (!f) { ok = false; break; }
        // out and back: the same point at the same speed, either way
        info.add(c.d, Vec4(dl * tm.ds / T), *f, c.th, c.sigma, c.dt, c.o.prediction.min_duty);
        info.add(c.d, Vec4(-dl * tm.ds / T), *f, c.th, c.sigma, c.dt, c.o.prediction.min_duty);
      }
      if (!ok) continue;
      info *= T / kPoints / c.dt;  // each point stands for the samples of its sixteenth
      // (one cycle: a rod counts where it is driven both ways at all)
      pairs.push_back({c.score_of(finish_prediction(c.r, info.total(0), c.o.prediction.max_relative_error)), a, b});
    }
  std::sort(pairs.begin(), pairs.end(), [](const CandidatePair& x, const CandidatePair& y) { return x.score < y.score; });
  return pairs;
}

// the cycle A -> B -> A planned: each leg's least certified T over the corners, then the leg certified
// at every corner at T_factor times it, and its information (predict_masses' sum, kept as a matrix);
// false where a leg cannot be planned or certified
bool plan_design_cycle(const MassDesignContext& c, const CandidateEnd& A, const CandidateEnd& B, double (&T)[2], Information& info) {
  for (int leg = 0; leg < 2; ++leg) {
    const CandidateEnd &from = leg ? B : A, &to = leg ? A : B;
    for (const BoxCorner& k : c.corners) {
      PlanOptions po;
      po.law = Law::link_sine, po.payload = k.payload, po.figures = false, po.end_lengths = to.l;
      auto p = plan(k.r, from.l, to.q.p_OM, po);
      if (!p || p->verdict == Plan::Verdict::no_duration || !p->least_T) return false;
      T[leg] = std::max(T[leg], *p->least_T);
    }
    T[leg] *= c.o.T_factor;
    const Trajectory tr = Trajectory::link_space(c.inner, from.l, to.l, T[leg]);
    bool ok = true;
    for (const BoxCorner& k : c.corners) {
      const auto cert = certify(k.r, tr, k.payload);
      ok = ok && cert && cert->feasible();
    }
    if (!ok) return false;
    // the leg's information: predict_masses' sum, kept as a matrix
    const double Tl = tr.duration();
    for (double t = 0.5 * c.dt; t < Tl; t += c.dt) {
      const MotionState ms = tr.at(t);
      auto f = ms.ok ? c.regressor(ms.q, ms.qdd) : Outcome<ForceRegressor>(Error{Error::Code::singular, ""});
      if (f) info.add(c.d, Vec4(ms.ld[0], ms.ld[1], ms.ld[2], ms.ld[3]), *f, c.th, c.sigma, c.dt, c.o.prediction.min_duty);
    }
  }
  return true;
}

}  // namespace

Outcome<MassDesign> design_mass_move(const Robot& r, const MassDesignOptions& o) {
  if (auto checked = check_design_options(o); !checked) return checked.error();
  // the robot the ends are drawn in: the ranges pulled in by the margin
  RobotSpec ss = r.spec;
  for (auto& rg : ss.length) rg.min += o.margin, rg.max -= o.margin;
  auto inner = make_robot(ss);
  if (!inner) return inner.error();
  auto corners = mass_box_corners(r, *inner, o);
  if (!corners) return corners.error();
  const MassDesignContext c(r, *inner, *corners, o);
  const std::vector<CandidateEnd> ends = draw_candidate_ends(c, ss);
  if (ends.size() < 2) return Error{Error::Code::not_reachable, "design: no configuration holds every mass of the box at rest"};
  const std::vector<CandidatePair> pairs = score_candidate_pairs(c, ends);
  // the best few planned, and the cycle scored by its full prediction
  MassDesign best;
  double best_score = kInf;
  int planned = 0;
  for (const CandidatePair& pr : pairs) {
    if (planned >= 16) break;
    ++planned;
    const CandidateEnd &A = ends[pr.a], &B = ends[pr.b];
    double T[2] = {0, 0};
    Information info;
    if (!plan_design_cycle(c, A, B, T, info)) continue;
    ++best.certified;
    const MassPrediction one = finish_prediction(r, info.total(0), o.prediction.max_relative_error);
    if (c.score_of(one) < best_score) {
      best_score = c.score_of(one);
      best.start = A.l, best.end = B.l, best.q_start = A.q, best.q_end = B.q, best.T_out = T[0], best.T_back = T[1];
      best.one_cycle = one;
      // as many cycles as the target takes (the information adds up: the errors fall as 1/sqrt(cycles))
      const double need = best_score / o.target_relative_error;
      const double cycles = std::ceil(need * need - 1e-9);
      best.cycles = cycles >= o.max_cycles ? o.max_cycles : std::max(1, static_cast<int>(cycles));
      Information all = info;
      all *= best.cycles;
      best.prediction = finish_prediction(r, all.total(o.prediction.min_driven), o.prediction.max_relative_error);
    }
  }
  best.evaluated = static_cast<int>(pairs.size());
  if (!(best_score < kInf)) return Error{Error::Code::not_reachable, "design: no candidate cycle is certified feasible for every mass of the box"};
  return best;
}

}  // namespace tripod
