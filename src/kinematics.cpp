#include "tripod/kinematics.hpp"

#include <cmath>

#include <Eigen/LU>

namespace tripod {

Vec3 p_OA(const Robot& r, double phi) {
  return Vec3(0, -r.spec.OA * std::sin(phi), r.spec.OA * std::cos(phi));
}
Vec3 p_OB(const Robot& r) { return Vec3(r.spec.OB, 0, 0); }
Vec3 p_OC(const Robot& r) { return Vec3(-r.spec.OB, 0, 0); }
Vec3 p_OD(const Robot& r) { return Vec3(0, -r.spec.OK, -r.spec.DK); }

Lengths inverse_kinematics(const Robot& r, const Pose& q) {
  const double x = q.p_OM.x(), y = q.p_OM.y(), z = q.p_OM.z();
  const double s = std::sin(q.phi), c = std::cos(q.phi);
  const double OA = r.spec.OA, OB = r.spec.OB;
  const double ay = y + OA * s, az = z - OA * c;       // M - A, y and z
  const double yz2 = y * y + z * z;
  const double dy4 = r.spec.OK - OA * s, dz4 = OA * c + r.spec.DK;  // A - D
  return Lengths{std::sqrt(x * x + ay * ay + az * az), std::sqrt((x - OB) * (x - OB) + yz2),
                 std::sqrt((x + OB) * (x + OB) + yz2), std::sqrt(dy4 * dy4 + dz4 * dz4)};
}

Outcome<Pose> forward_kinematics(const Robot& r, const Lengths& l, Branch b) {
  double s, c;
  return forward_kinematics(r, l, b, s, c);
}

Outcome<Pose> forward_kinematics(const Robot& r, const Lengths& l, Branch b, double& sin_phi, double& cos_phi) {
  for (double li : l)
    if (!(li > 0) || !std::isfinite(li))
      return Error{Error::Code::invalid_argument, "link lengths must be positive and finite"};
  const double l1s = l[0] * l[0], l2s = l[1] * l[1], l3s = l[2] * l[2], l4s = l[3] * l[3];
  // phi from link 4: OK sin(phi) - DK cos(phi) = R sin(phi - psi)
  const double sa = (r.c_l4 - l4s) * r.inv_2OA_R;
  if (sa < -1 || sa > 1)
    return Error{Error::Code::not_assemblable, "link 4 cannot join D to the base at this length"};
  const double ca = std::sqrt(1 - sa * sa);
  const double sphi = r.sin_psi * ca + r.cos_psi * sa;
  const double cphi = r.cos_psi * ca - r.sin_psi * sa;
  // the gripper from links 1..3, in base coordinates (x, u, v)
  const double OA = r.spec.OA, OB = r.spec.OB;
  const double x = (l3s - l2s) * r.inv_4OB;
  const double m2 = 0.5 * (l2s + l3s) - OB * OB;        // |OM|^2
  const double v = (m2 + OA * OA - l1s) * r.inv_2OA;
  const double u2 = m2 - x * x - v * v;
  if (u2 < 0)
    return Error{Error::Code::not_assemblable, "links 1, 2 and 3 cannot meet in one point at these lengths"};
  const double u = b == Branch::working ? std::sqrt(u2) : -std::sqrt(u2);
  sin_phi = sphi, cos_phi = cphi;
  return Pose{Vec3(x, u * cphi - v * sphi, u * sphi + v * cphi), r.psi + std::asin(sa)};
}

Branch branch_of(const Robot&, const Pose& q) {
  const double u = q.p_OM.y() * std::cos(q.phi) + q.p_OM.z() * std::sin(q.phi);
  return u >= 0 ? Branch::working : Branch::mirror;
}

namespace {

struct Parts {
  Vec3 e1, e2, e3;   // unit vectors along links 1..3, from their hinges towards M
  double J14 = 0;    // dl1/dphi
  double J44 = 0;    // dl4/dphi
  double l4 = 0;
};

Parts parts(const Robot& r, const Pose& q) {
  const double OA = r.spec.OA;
  const double s = std::sin(q.phi), c = std::cos(q.phi);
  const Vec3 A(0, -OA * s, OA * c);
  const Vec3 dA(0, -OA * c, -OA * s);  // dA/dphi
  const Vec3 AD = A - p_OD(r);
  Parts p;
  const Vec3 MA = q.p_OM - A;
  p.e1 = MA.normalized();
  p.e2 = (q.p_OM - p_OB(r)).normalized();
  p.e3 = (q.p_OM - p_OC(r)).normalized();
  p.J14 = -p.e1.dot(dA);
  p.l4 = AD.norm();
  p.J44 = AD.dot(dA) / p.l4;
  return p;
}

Singularity measure(const Robot& r, const Parts& p) {
  Eigen::Matrix3d E;
  E << p.e1.transpose(), p.e2.transpose(), p.e3.transpose();
  Singularity s;
  s.gripper = std::abs(E.determinant());
  s.base = std::abs(p.J44) / r.spec.OA;
  s.measure = std::min(s.gripper, s.base);
  s.singular = !(s.measure >= r.spec.singularity_threshold);
  return s;
}

Error singular_error(const Singularity& s) {
  return Error{Error::Code::singular,
               s.gripper < s.base ? "singular pose: the gripper lies in the plane of hinges A, B, C"
                                  : "singular pose: link 4 is square to the path of hinge A"};
}

}  // namespace

Mat4 jacobian(const Robot& r, const Pose& q) { return jacobian(r, q, nullptr); }

Singularity singularity(const Robot& r, const Pose& q) { return measure(r, parts(r, q)); }

Mat4 jacobian(const Robot& r, const Pose& q, Singularity* s) {
  const Parts p = parts(r, q);
  if (s) *s = measure(r, p);
  Mat4 J = Mat4::Zero();
  J.block<1, 3>(0, 0) = p.e1.transpose();
  J.block<1, 3>(1, 0) = p.e2.transpose();
  J.block<1, 3>(2, 0) = p.e3.transpose();
  J(0, 3) = p.J14;
  J(3, 3) = p.J44;
  return J;
}

Outcome<Mat4> inverse_jacobian(const Robot& r, const Pose& q) {
  const Parts p = parts(r, q);
  const Singularity s = measure(r, p);
  if (s.singular) return singular_error(s);
  Eigen::Matrix3d E;
  E << p.e1.transpose(), p.e2.transpose(), p.e3.transpose();
  const Eigen::Matrix3d Ei = E.inverse();
  Mat4 Ji = Mat4::Zero();
  Ji.block<3, 3>(0, 0) = Ei;
  // dp/dl4 through phi: E dp = (-J14 dphi, 0, 0), dphi = dl4 / J44
  Ji.block<3, 1>(0, 3) = -Ei.col(0) * p.J14 / p.J44;
  Ji(3, 3) = 1 / p.J44;
  return Ji;
}

LinkFrame link_frame(const Robot& r, const Pose& q) { return link_frame(r, q, std::sin(q.phi), std::cos(q.phi)); }

LinkFrame link_frame(const Robot& r, const Pose& q, double sin_phi, double cos_phi) {
  LinkFrame f;
  const double OA = r.spec.OA;
  f.s = sin_phi, f.c = cos_phi;
  f.A = Vec3(0, -OA * f.s, OA * f.c);
  f.dA = Vec3(0, -OA * f.c, -OA * f.s);
  const Vec3 rv[4] = {q.p_OM - f.A, q.p_OM - p_OB(r), q.p_OM - p_OC(r), f.A - p_OD(r)};
  for (int i = 0; i < 4; ++i) {
    f.l[i] = std::sqrt(rv[i].squaredNorm());
    f.e[i] = rv[i] / f.l[i];
  }
  f.c23 = f.e[1].cross(f.e[2]), f.c31 = f.e[2].cross(f.e[0]), f.c12 = f.e[0].cross(f.e[1]);
  f.det = f.e[0].dot(f.c23);
  f.J14 = -f.e[0].dot(f.dA);
  f.J44 = f.e[3].dot(f.dA);
  f.sing.gripper = std::abs(f.det);
  f.sing.base = std::abs(f.J44) / OA;
  f.sing.measure = std::min(f.sing.gripper, f.sing.base);
  f.sing.singular = !(f.sing.measure >= r.spec.singularity_threshold);
  return f;
}

Outcome<Vec4> pose_rates(const LinkFrame& f, const Vec4& ld) {
  if (f.sing.singular) return Error{Error::Code::singular, "singular pose: its Jacobian cannot be inverted"};
  // the tilt from link 4 alone; then E Mdot = (ld1 - J14 phidot, ld2, ld3) by the triple products
  const double phid = ld[3] / f.J44;
  const Vec3 b(ld[0] - f.J14 * phid, ld[1], ld[2]);
  const Vec3 Md = (b[0] * f.c23 + b[1] * f.c31 + b[2] * f.c12) / f.det;
  return Vec4(Md[0], Md[1], Md[2], phid);
}

Vec4 length_rates(const LinkFrame& f, const Vec4& qd) {
  const Vec3 Md = qd.head<3>();
  return Vec4(f.e[0].dot(Md) + f.J14 * qd[3], f.e[1].dot(Md), f.e[2].dot(Md), f.J44 * qd[3]);
}

Vec4 velocity_terms(const LinkFrame& f, const Vec4& qd) {
  // l = |r|: ldd = e . rdd + (|rd|^2 - (e . rd)^2) / l; the terms of rdd without qdd: +A phid^2 for
  // link 1 (r = M - A, d2A/dphi2 = -A), -A phid^2 for link 4 (r = A - D)
  const Vec3 Md = qd.head<3>();
  const double ph = qd[3], ph2 = ph * ph;
  const Vec3 Ad = f.dA * ph;
  auto bend = [](const Vec3& e, const Vec3& rd, double l) {
    const double ed = e.dot(rd);
    return (rd.squaredNorm() - ed * ed) / l;
  };
  return Vec4(f.e[0].dot(f.A) * ph2 + bend(f.e[0], Md - Ad, f.l[0]), bend(f.e[1], Md, f.l[1]), bend(f.e[2], Md, f.l[2]),
              -f.e[3].dot(f.A) * ph2 + bend(f.e[3], Ad, f.l[3]));
}

Outcome<Vec4> pose_rates(const Robot& r, const Pose& q, const Vec4& ldot) {
  auto Ji = inverse_jacobian(r, q);
  if (!Ji) return Ji.error();
  return Vec4(*Ji * ldot);
}

}  // namespace tripod
