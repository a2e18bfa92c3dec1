#include "tripod/dynamics.hpp"

#include <cmath>

#include <Eigen/LU>
#include <boost/numeric/odeint.hpp>

namespace tripod {

double gripper_mass(const Robot& r, double payload) { return r.spec.m + payload; }

namespace {

Vec4 mass_diag(const Robot& r, double payload) {
  const double m = gripper_mass(r, payload);
  return Vec4(m, m, m, r.spec.m_A * r.spec.OA * r.spec.OA);
}

Pose pose_of(const Vec4& q) { return Pose{q.head<3>(), q[3]}; }

}  // namespace

Outcome<Vec4> inverse_dynamics(const Robot& r, const Pose& q, const Vec4& qdd, double payload) {
  if (!q.p_OM.allFinite() || !std::isfinite(q.phi) || !qdd.allFinite()) return Error{Error::Code::invalid_argument, "pose and accelerations must be finite"};
  if (auto m = check_payload(payload); !m) return m.error();
  // J^T F = Mq qdd + G, solved by its block structure: the gripper's three rows give F1..F3 through the
  // unit link vectors e1, e2, e3 (Cramer's rule with their triple product), the tilt row then gives F4
  const double OA = r.spec.OA, s = std::sin(q.phi), c = std::cos(q.phi), g = r.spec.gravity;
  const Vec3& M = q.p_OM;
  const Vec3 r1 = M - Vec3(0, -OA * s, OA * c), r2 = M - Vec3(r.spec.OB, 0, 0), r3 = M - Vec3(-r.spec.OB, 0, 0);
  const Vec3 e1 = r1 / std::sqrt(r1.squaredNorm()), e2 = r2 / std::sqrt(r2.squaredNorm()), e3 = r3 / std::sqrt(r3.squaredNorm());
  const double dy4 = r.spec.OK - OA * s, dz4 = OA * c + r.spec.DK;  // A - D
  const double l4 = std::sqrt(dy4 * dy4 + dz4 * dz4);
  const double k4 = r.spec.OK * c + r.spec.DK * s;                  // dl4/dphi = -OA k4 / l4
  const double J14 = OA * (e1.y() * c + e1.z() * s);               // dl1/dphi
  const Vec3 c23 = e2.cross(e3), c31 = e3.cross(e1), c12 = e1.cross(e2);
  const double det = e1.dot(c23);
  // the distance to singularity, as singularity() measures it
  if (!(std::min(std::abs(det), std::abs(k4) / l4) >= r.spec.singularity_threshold))
    return Error{Error::Code::singular, "singular pose, the link forces are not determined"};
  const double m = gripper_mass(r, payload);
  // E^T F = b with E's rows e_i: F = (b . (e2 x e3), b . (e3 x e1), b . (e1 x e2)) / det
  const Vec3 b = (m / det) * (qdd.head<3>() + Vec3(0, 0, g));
  Vec4 F;
  F[0] = b.dot(c23);
  F[1] = b.dot(c31);
  F[2] = b.dot(c12);
  // the tilt row: m_A OA^2 phidd - m_A g OA sin(phi) = dl1/dphi F1 + dl4/dphi F4
  F[3] = (J14 * F[0] - r.spec.m_A * OA * (OA * qdd[3] - g * s)) * l4 / (OA * k4);
  if (!F.allFinite()) return Error{Error::Code::invalid_argument, "the forces are not finite (the accelerations or the payload are too large)"};
  return F;
}

Outcome<Vec4> inverse_dynamics(const Robot& r, const LinkFrame& f, const Vec4& qdd, double payload) {
  if (!qdd.allFinite()) return Error{Error::Code::invalid_argument, "accelerations must be finite"};
  if (auto m = check_payload(payload); !m) return m.error();
  if (f.sing.singular) return Error{Error::Code::singular, "singular pose, the link forces are not determined"};
  const double OA = r.spec.OA, g = r.spec.gravity, m = gripper_mass(r, payload);
  const Vec3 b = (m / f.det) * (qdd.head<3>() + Vec3(0, 0, g));
  Vec4 F;
  F[0] = b.dot(f.c23);
  F[1] = b.dot(f.c31);
  F[2] = b.dot(f.c12);
  // the tilt row: m_A OA^2 phidd - m_A g OA sin(phi) = J14 F1 + J44 F4
  F[3] = (r.spec.m_A * OA * (OA * qdd[3] - g * f.s) - f.J14 * F[0]) / f.J44;
  if (!F.allFinite()) return Error{Error::Code::invalid_argument, "the forces are not finite (the accelerations or the payload are too large)"};
  return F;
}

namespace {

// qdd = Mq^-1 (J^T F - G) written out, given sin and cos of the tilt (the simulation's inner loop);
// inv_m = 1 / (m + payload), inv_I = 1 / (m_A OA^2)
Vec4 forward_sc(const Robot& r, const Vec4& q, double s, double c, const Vec4& F, double inv_m, double inv_I) {
  const double OA = r.spec.OA, OB = r.spec.OB, OK = r.spec.OK, DK = r.spec.DK, g = r.spec.gravity;
  const double x = q[0], y = q[1], z = q[2];
  const double a1y = y + OA * s, a1z = z - OA * c;        // M - A
  const double d2 = x - OB, d3 = x + OB, yz2 = y * y + z * z;
  const double dy4 = OK - OA * s, dz4 = OA * c + DK;      // A - D
  const double l1 = std::sqrt(x * x + a1y * a1y + a1z * a1z);
  const double l2 = std::sqrt(d2 * d2 + yz2), l3 = std::sqrt(d3 * d3 + yz2);
  const double l4 = std::sqrt(dy4 * dy4 + dz4 * dz4);
  const double f1 = F[0] / l1, f2 = F[1] / l2, f3 = F[2] / l3, f4 = F[3] / l4, f23 = f2 + f3;
  // dl1/dphi = OA (y c + z s) / l1, dl4/dphi = -OA (OK c + DK s) / l4
  return Vec4((f1 * x + f2 * d2 + f3 * d3) * inv_m, (f1 * a1y + f23 * y) * inv_m, (f1 * a1z + f23 * z) * inv_m - g,
              OA * (f1 * (y * c + z * s) - f4 * (OK * c + DK * s) + r.spec.m_A * g * s) * inv_I);
}

}  // namespace

Vec4 forward_dynamics(const Robot& r, const Pose& q, const Vec4& F, double payload) {
  Vec4 qv;
  qv << q.p_OM, q.phi;
  return forward_sc(r, qv, std::sin(q.phi), std::cos(q.phi), F, 1 / gripper_mass(r, payload),
                    1 / (r.spec.m_A * r.spec.OA * r.spec.OA));
}

Outcome<Vec4> forward_dynamics_checked(const Robot& r, const Pose& q, const Vec4& F, double payload) {
  if (!q.p_OM.allFinite() || !std::isfinite(q.phi) || !F.allFinite()) return Error{Error::Code::invalid_argument, "pose and forces must be finite"};
  if (auto m = check_payload(payload); !m) return m.error();
  if (singularity(r, q).singular) return Error{Error::Code::singular, "singular pose, the link directions are not determined"};
  const Vec4 a = forward_dynamics(r, q, F, payload);
  if (!a.allFinite()) return Error{Error::Code::invalid_argument, "the accelerations are not finite (the forces are too large)"};
  return a;
}

double potential_energy(const Robot& r, const Pose& q, double payload) {
  const double g = r.spec.gravity;
  return gripper_mass(r, payload) * g * q.p_OM.z() + r.spec.m_A * g * r.spec.OA * std::cos(q.phi);
}

double kinetic_energy(const Robot& r, const Vec4& qd, double payload) {
  return 0.5 * mass_diag(r, payload).dot(qd.cwiseProduct(qd));
}

DynState rk4_step(const Robot& r, const DynState& s, double h, const Vec4& F, double payload) {
  // one sincos per step: the stages' tilts differ from the step's by a small d, and
  // sin(phi + d), cos(phi + d) follow by the angle sums with short series for sin d, cos d
  const double s0 = std::sin(s.q[3]), c0 = std::cos(s.q[3]);
  const double inv_m = 1 / gripper_mass(r, payload), inv_I = 1 / (r.spec.m_A * r.spec.OA * r.spec.OA);
  auto acc = [&](const Vec4& q) {
    const double d = q[3] - s.q[3];
    double sn, cs;
    if (std::abs(d) < 1e-3) {
      const double d2 = d * d;
      const double sd = d * (1 - d2 / 6 * (1 - d2 / 20)), cd = 1 - d2 / 2 * (1 - d2 / 12 * (1 - d2 / 30));
      sn = s0 * cd + c0 * sd, cs = c0 * cd - s0 * sd;
    } else {
      sn = std::sin(q[3]), cs = std::cos(q[3]);
    }
    return forward_sc(r, q, sn, cs, F, inv_m, inv_I);
  };
  const Vec4 k1v = acc(s.q), k1q = s.qd;
  const Vec4 k2v = acc(s.q + 0.5 * h * k1q), k2q = s.qd + 0.5 * h * k1v;
  const Vec4 k3v = acc(s.q + 0.5 * h * k2q), k3q = s.qd + 0.5 * h * k2v;
  const Vec4 k4v = acc(s.q + h * k3q), k4q = s.qd + h * k3v;
  DynState o;
  o.t = s.t + h;
  o.q = s.q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q);
  o.qd = s.qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
  return o;
}

VerletIntegrator::VerletIntegrator(const Robot& r, const DynState& start, double payload)
    : r_(&r), inv_m_(1 / gripper_mass(r, payload)), inv_I_(1 / (r.spec.m_A * r.spec.OA * r.spec.OA)), s_(start) {
  update_map();
}

void VerletIntegrator::update_map() {
  const RobotSpec& sp = r_->spec;
  const double phi = s_.q[3], d = phi - phi_sc_;
  // the tilt moves little in a step: sin, cos by the angle sums with short series, a fresh sincos
  // now and then (and on a large change) so that rounding does not accumulate
  if (since_sincos_ == 0 || since_sincos_ >= 1024 || !(std::abs(d) < 1e-3)) {
    sn_ = std::sin(phi), cs_ = std::cos(phi), since_sincos_ = 1;
  } else {
    const double d2 = d * d;
    const double sd = d * (1 - d2 / 6 * (1 - d2 / 20)), cd = 1 - d2 / 2 * (1 - d2 / 12 * (1 - d2 / 30));
    const double sn = sn_ * cd + cs_ * sd, cs = cs_ * cd - sn_ * sd;
    sn_ = sn, cs_ = cs, ++since_sincos_;
  }
  phi_sc_ = phi;
  const double OA = sp.OA, x = s_.q[0], y = s_.q[1], z = s_.q[2];
  const double a1y = y + OA * sn_, a1z = z - OA * cs_;    // M - A
  const double d2 = x - sp.OB, d3 = x + sp.OB, yz2 = y * y + z * z;
  const double dy4 = sp.OK - OA * sn_, dz4 = OA * cs_ + sp.DK;  // A - D
  const double r1 = 1 / std::sqrt(x * x + a1y * a1y + a1z * a1z), i1 = inv_m_ * r1;
  const double i2 = inv_m_ / std::sqrt(d2 * d2 + yz2), i3 = inv_m_ / std::sqrt(d3 * d3 + yz2);
  const double i4 = 1 / std::sqrt(dy4 * dy4 + dz4 * dz4);
  map_.w[0][0] = x * i1, map_.w[0][1] = a1y * i1, map_.w[0][2] = a1z * i1;
  map_.w[1][0] = d2 * i2, map_.w[1][1] = y * i2, map_.w[1][2] = z * i2;
  map_.w[2][0] = d3 * i3, map_.w[2][1] = y * i3, map_.w[2][2] = z * i3;
  // dl1/dphi = OA (y c + z s) / l1, dl4/dphi = -OA (OK c + DK s) / l4
  map_.j1 = OA * (y * cs_ + z * sn_) * r1 * inv_I_;
  map_.j4 = -OA * (sp.OK * cs_ + sp.DK * sn_) * i4 * inv_I_;
  map_.b3 = sp.m_A * sp.gravity * OA * sn_ * inv_I_;
}

Vec4 VerletIntegrator::acc(const Vec4& F) const {
  const auto& w = map_.w;
  return Vec4(F[0] * w[0][0] + F[1] * w[1][0] + F[2] * w[2][0], F[0] * w[0][1] + F[1] * w[1][1] + F[2] * w[2][1],
              F[0] * w[0][2] + F[1] * w[1][2] + F[2] * w[2][2] - r_->spec.gravity,
              F[0] * map_.j1 + F[3] * map_.j4 + map_.b3);
}

const DynState& VerletIntegrator::step(double h, const Vec4& F) {
  s_.qd += 0.5 * h * acc(F);  // the half kick at the start, on the map of this pose
  s_.q += h * s_.qd;          // the drift
  update_map();               // the one evaluation of the step
  s_.qd += 0.5 * h * acc(F);  // the half kick at the end
  s_.t += h;
  return s_;
}

std::vector<DynState> simulate(const Robot& r, const DynState& start, double t_end, double dt_out,
                               const std::function<Vec4(double, const DynState&)>& forces, double payload,
                               double abs_tol, double rel_tol) {
  namespace ode = boost::numeric::odeint;
  using State = std::array<double, 8>;
  auto rhs = [&](const State& x, State& dx, double t) {
    DynState s;
    s.t = t;
    for (int i = 0; i < 4; ++i) s.q[i] = x[i], s.qd[i] = x[4 + i];
    const Vec4 a = forward_dynamics(r, pose_of(s.q), forces(t, s), payload);
    for (int i = 0; i < 4; ++i) dx[i] = x[4 + i], dx[4 + i] = a[i];
  };
  State x{};
  for (int i = 0; i < 4; ++i) x[i] = start.q[i], x[4 + i] = start.qd[i];
  std::vector<DynState> out{start};
  auto stepper = ode::make_dense_output(abs_tol, rel_tol, ode::runge_kutta_dopri5<State>());
  const int n = static_cast<int>(std::ceil((t_end - start.t) / dt_out - 1e-9));
  std::vector<double> times;
  for (int k = 1; k <= n; ++k) times.push_back(std::min(start.t + k * dt_out, t_end));
  auto observer = [&](const State& xs, double t) {
    if (t <= start.t) return;
    DynState s;
    s.t = t;
    for (int i = 0; i < 4; ++i) s.q[i] = xs[i], s.qd[i] = xs[4 + i];
    out.push_back(s);
  };
  std::vector<double> all{start.t};
  all.insert(all.end(), times.begin(), times.end());
  ode::integrate_times(stepper, rhs, x, all.begin(), all.end(), dt_out / 10, observer);
  return out;
}

}  // namespace tripod
