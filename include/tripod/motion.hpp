#pragma once
//! Motion laws (section 5 and 6): trajectories that give, at any time, the link lengths and the
//! gripper pose with their first and second derivatives, analytically.

#include <array>
#include <string>
#include <vector>

#include "tripod/kinematics.hpp"

namespace tripod {

//! The laws. link_sine: eq. 5 in link space. line_cubic: the straight line M0 -> Mk with eq. 14's
//! cubic timing (phi by eq. 17, the same cubic). line_soft: the straight line with a quintic timing,
//! zero velocity and acceleration at both ends (phi with the same quintic). fastest: the link-space
//! straight line of link_sine with the time-optimal timing (topp.hpp). blend: a re-target's move, from
//! a moving state to rest (Trajectory::blend); not a law a user asks for (parse_law does not take it).
enum class Law { link_sine, line_cubic, line_soft, fastest, blend };
const char* law_name(Law law);
//! A law by its name (link-sine, line-cubic, line-soft, fastest); fails (invalid_argument) for any other.
Outcome<Law> parse_law(const std::string& s);

//! A normalised timing s(tau) on tau in [0, 1], s(0) = 0, s(1) = 1, with its derivatives d/dtau.
struct Timing {
  double s, ds, dds;
};
Timing sine_timing(double tau);     //!< eq. 5: tau - sin(2 pi tau) / (2 pi)
Timing cubic_timing(double tau);    //!< eq. 14: 3 tau^2 - 2 tau^3
Timing quintic_timing(double tau);  //!< 10 tau^3 - 15 tau^4 + 6 tau^5

//! The state of a move at time t.
struct MotionState {
  double t = 0;
  Lengths l{}, ld{}, ldd{};          //!< link lengths [m] and their rates [m/s], [m/s^2]
  Pose q;                            //!< gripper pose
  Vec4 qd = Vec4::Zero(), qdd = Vec4::Zero();  //!< (x, y, z, phi) rates
  bool ok = true;                    //!< false where the pose could not be found (not assemblable, singular)
};

//! l_ddot from pose, rates and accelerations: ldd = J qdd + c(q, qd), c the velocity-product terms.
Vec4 length_accelerations(const Robot& r, const Pose& q, const Vec4& qd, const Vec4& qdd);

//! A piecewise-constant-acceleration timing s(t) (the time-optimal one): knots s_k, rates sd_k.
struct TabulatedTiming {
  std::vector<double> t, s, sd, sdd;  //!< knot times, positions, rates; sdd per segment
  Timing at(double time) const;       //!< s, ds/dt, d2s/dt2 (not normalised by T)
};

//! A move from l0 (pose q0) to lk (pose qk) in time T by one law.
class Trajectory {
 public:
  //! Link-space law (link_sine): every link from l0 to lk.
  static Trajectory link_space(const Robot& r, const Lengths& l0, const Lengths& lk, double T);
  //! Line law (line_cubic, line_soft): the gripper along q0 -> qk (tilt by the same timing).
  static Trajectory line(const Robot& r, Law law, const Pose& q0, const Pose& qk, double T);
  //! Link-space line with a tabulated timing (fastest).
  static Trajectory link_space_timed(const Robot& r, const Lengths& l0, const Lengths& lk, TabulatedTiming timing);
  //! A re-target's move (blend): every link by a quintic in tau = t / T from l0 with rate ld0 and
  //! acceleration ldd0 (a running move's state) to lk at rest (rate and acceleration 0), in time T.
  //! l(t) = l0 + sum_k c_k tau^k (k = 1..5): c1 = ld0 T, c2 = ldd0 T^2 / 2, and c3..c5 from the end's
  //! three conditions. The path depends on T (its start's rates scale with it).
  static Trajectory blend(const Robot& r, const Lengths& l0, const Vec4& ld0, const Vec4& ldd0, const Lengths& lk, double T);

  Law law() const { return law_; }
  double duration() const { return T_; }
  MotionState at(double t) const { return at(t, nullptr); }
  //! The same, leaving the pose's LinkFrame in *frame (when not null, and the pose was found).
  MotionState at(double t, LinkFrame* frame) const;
  //! Only the lengths and the pose at t (no rates): Error not_assemblable where the pose cannot be
  //! found (lengths(t) still gives the lengths).
  struct Placement {
    Lengths l;
    Pose q;
  };
  Outcome<Placement> place(double t) const;
  //! Only the lengths at t.
  Lengths lengths(double t) const;
  //! Only link `link`'s rate (1..4) at t [m/s], as at(t).ld[link - 1] gives it, for less work (NaN for
  //! another link number).
  double rate(double t, int link) const;
  const Lengths& l0() const { return l0_; }
  const Lengths& lk() const { return lk_; }
  const Pose& q0() const { return q0_; }
  const Pose& qk() const { return qk_; }
  const TabulatedTiming& timing() const { return tab_; }  //!< the fastest law's table (empty otherwise)
  //! blend: the quintic's coefficients c_k[i] (k = 0..5, c_0 = 0) of link i in tau; zero otherwise
  const std::array<Vec4, 6>& poly() const { return poly_; }
  //! blend: the lengths and their first two derivatives in tau (d/dtau, d2/dtau2) at tau in [0, 1]
  void poly_at(double tau, Vec4& p, Vec4& dp, Vec4& ddp) const;

 private:
  const Robot* r_ = nullptr;
  Law law_ = Law::link_sine;
  double T_ = 1;
  Lengths l0_{}, lk_{};
  Pose q0_, qk_;
  Branch branch_ = Branch::working;
  TabulatedTiming tab_;
  std::array<Vec4, 6> poly_{Vec4::Zero(), Vec4::Zero(), Vec4::Zero(), Vec4::Zero(), Vec4::Zero(), Vec4::Zero()};
};

}  // namespace tripod
