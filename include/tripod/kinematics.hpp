#pragma once
//! Kinematics of eqs. 1 and 2: gripper pose q = (x, y, z, phi) <-> link lengths l = (l1, l2, l3, l4).

#include <array>

#include <Eigen/Core>

#include "tripod/robot.hpp"

namespace tripod {

//! Gripper pose in the tripod frame: p_OM = (x, y, z) [m] and base tilt phi [rad].
struct Pose {
  Vec3 p_OM = Vec3::Zero();
  double phi = 0;
};

using Lengths = std::array<double, 4>;  //!< l1..l4 [m]
using Mat4 = Eigen::Matrix4d;
using Vec4 = Eigen::Vector4d;


//! Position of hinge A of link 1 on the base tilted by phi, p_OA [m].
Vec3 p_OA(const Robot& r, double phi);
//! Fixed hinges: p_OB, p_OC, p_OD [m].
Vec3 p_OB(const Robot& r);
Vec3 p_OC(const Robot& r);
Vec3 p_OD(const Robot& r);

//! Inverse kinematics, eq. 1. Always defined (lengths may lie outside their ranges: see limits.hpp).
Lengths inverse_kinematics(const Robot& r, const Pose& q);

//! Forward kinematics, eq. 2, in closed form. Fails (not_assemblable) when no configuration realises
//! the lengths: link 4 out of reach of the base's circle, or links 1..3 not meeting in a point.
//! phi is the root on the working side of the tilt axis (|phi - psi| <= pi/2, docs/model.md).
Outcome<Pose> forward_kinematics(const Robot& r, const Lengths& l, Branch b = Branch::working);
//! The same, also giving sin(phi) and cos(phi) (which it finds without trigonometry).
Outcome<Pose> forward_kinematics(const Robot& r, const Lengths& l, Branch b, double& sin_phi, double& cos_phi);

//! The branch a pose is on.
Branch branch_of(const Robot& r, const Pose& q);

//! Jacobian J = dl/dq (4x4, q = (x, y, z, phi)): ldot = J qdot.
Mat4 jacobian(const Robot& r, const Pose& q);

//! Distance to singularity, in [0, 1]: `gripper` = |det| of the three unit link vectors at M (0 when M
//! lies in the plane of A, B, C); `base` = |cos| of the angle between link 4 and the path of A (0 when
//! link 4 is square to it). `measure` is the smaller.
struct Singularity {
  double gripper = 0;
  double base = 0;
  double measure = 0;
  bool singular = false;  //!< measure below the robot's singularity_threshold
};
Singularity singularity(const Robot& r, const Pose& q);
//! The Jacobian and the distance to singularity together (one evaluation of the geometry).
Mat4 jacobian(const Robot& r, const Pose& q, Singularity* s);

//! The geometry that every derivative at one pose shares, evaluated once (one sine and cosine of the
//! tilt, four square roots): for checks that need rates, accelerations, forces and hinge angles at
//! the same pose. The functions above compute the same quantities one at a time.
struct LinkFrame {
  double s = 0, c = 1;                  //!< sin, cos of phi
  Vec3 A = Vec3::Zero();                //!< p_OA
  Vec3 dA = Vec3::Zero();               //!< dA/dphi (and d2A/dphi2 = -A)
  std::array<Vec3, 4> e{};              //!< unit vectors: from hinges A, B, C to M; from D to A
  Lengths l{};                          //!< |M - A|, |M - B|, |M - C|, |A - D|
  Vec3 c23 = Vec3::Zero(), c31 = Vec3::Zero(), c12 = Vec3::Zero();  //!< e2 x e3, e3 x e1, e1 x e2
  double det = 0;                       //!< e1 . (e2 x e3): the rows e1..e3 invert to [c23 c31 c12] / det
  double J14 = 0, J44 = 0;              //!< dl1/dphi, dl4/dphi
  Singularity sing;                     //!< as singularity() reports it
};
LinkFrame link_frame(const Robot& r, const Pose& q);
//! The same, given sin(phi) and cos(phi) already.
LinkFrame link_frame(const Robot& r, const Pose& q, double sin_phi, double cos_phi);
//! qdot from ldot at the frame's pose; Error singular where the frame is.
Outcome<Vec4> pose_rates(const LinkFrame& f, const Vec4& ldot);
//! ldot = J qdot at the frame's pose.
Vec4 length_rates(const LinkFrame& f, const Vec4& qd);
//! The velocity-product terms c of ldd = J qdd + c(q, qd) at the frame's pose.
Vec4 velocity_terms(const LinkFrame& f, const Vec4& qd);

//! Inverse Jacobian: qdot from ldot. Fails (singular) instead of dividing through a singular pose.
Outcome<Vec4> pose_rates(const Robot& r, const Pose& q, const Vec4& ldot);
//! The inverse Jacobian itself, dq/dl, or singular.
Outcome<Mat4> inverse_jacobian(const Robot& r, const Pose& q);

}  // namespace tripod
