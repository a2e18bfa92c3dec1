#include "tripod/kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "test_util.hpp"
#include "tripod/limits.hpp"

using namespace tripod;
using tripod::test::paper_robot;

namespace {

// eq. 2 exactly as the paper prints it, with phi given
Vec3 paper_eq2(const Robot& r, const Lengths& l, double phi) {
  const double OB = r.spec.OB, OA = r.spec.OA;
  const double l1s = l[0] * l[0], l2s = l[1] * l[1], l3s = l[2] * l[2];
  const double A = -l1s + 0.5 * l2s + 0.5 * l3s;
  const double x = (l3s - l2s) / (4 * OB);
  const double root = std::sqrt(l1s - (l3s - l2s) * (l3s - l2s) / (16 * OB * OB) -
                                (A - OB * OB - OA * OA) * (A - OB * OB - OA * OA) / (4 * OA * OA));
  const double w = (A - OB * OB + OA * OA) / (2 * OA);
  return Vec3(x, root * std::cos(phi) - w * std::sin(phi), root * std::sin(phi) + w * std::cos(phi));
}

}  // namespace

TEST(Kinematics, PaperInitialReading) {
  const Robot& r = paper_robot();
  const Lengths l0{1.400, 1.500, 1.352, 0.903};
  auto q = forward_kinematics(r, l0);
  ASSERT_TRUE(q.ok()) << q.error().message;
  // the paper rounds to 1 mm
  EXPECT_NEAR(q->p_OM.x(), -0.297, 1e-3);
  EXPECT_NEAR(q->p_OM.y(), 1.117, 1e-3);
  EXPECT_NEAR(q->p_OM.z(), 0.759, 1e-3);
  EXPECT_NEAR(q->phi, 0.323, 1e-3);
  const Lengths l = inverse_kinematics(r, Pose{Vec3(-0.297, 1.117, 0.759), 0.323});
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(l[i], l0[i], 1e-3) << "link " << i + 1;
  EXPECT_TRUE(check_limits(r, *q, l0).empty());
  EXPECT_EQ(branch_of(r, *q), Branch::working);
}

TEST(Kinematics, InverseByHand) {
  const Robot& r = paper_robot();
  // phi = 0: A = (0, 0, OA), so every length is a plain distance
  const Pose q{Vec3(0.2, 1.0, 0.3), 0.0};
  const Lengths l = inverse_kinematics(r, q);
  EXPECT_NEAR(l[0], std::sqrt(0.04 + 1.0 + (0.3 - 0.7911) * (0.3 - 0.7911)), 1e-15);
  EXPECT_NEAR(l[1], std::sqrt((0.2 - 0.3553) * (0.2 - 0.3553) + 1.0 + 0.09), 1e-15);
  EXPECT_NEAR(l[2], std::sqrt((0.2 + 0.3553) * (0.2 + 0.3553) + 1.0 + 0.09), 1e-15);
  EXPECT_NEAR(l[3], std::sqrt(0.5554 * 0.5554 + (0.7911 + 0.1) * (0.7911 + 0.1)), 1e-15);
}

TEST(Kinematics, ForwardMatchesThePapersEquation2) {
  const Robot& r = paper_robot();
  for (const Pose& q : test::sample_poses(r, 2000, 7)) {
    const Lengths l = inverse_kinematics(r, q);
    auto f = forward_kinematics(r, l, branch_of(r, q));
    ASSERT_TRUE(f.ok());
    if (branch_of(r, q) != Branch::working) continue;  // the paper's root is the positive one
    EXPECT_LT((paper_eq2(r, l, f->phi) - f->p_OM).norm(), 1e-10);
  }
}

TEST(Kinematics, RoundTripOverTheServiceArea) {
  const Robot& r = paper_robot();
  const auto poses = test::sample_poses(r, 100000, 42);
  double worst_p = 0, worst_phi = 0;
  int mirror = 0;
  for (const Pose& q : poses) {
    const Branch b = branch_of(r, q);
    mirror += b == Branch::mirror;
    auto f = forward_kinematics(r, inverse_kinematics(r, q), b);
    ASSERT_TRUE(f.ok()) << f.error().message;
    worst_p = std::max(worst_p, (f->p_OM - q.p_OM).norm());
    worst_phi = std::max(worst_phi, std::abs(f->phi - q.phi));
  }
  EXPECT_LT(worst_p, 1e-9);
  EXPECT_LT(worst_phi, 1e-9);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", worst_p);
  RecordProperty("worst_position_error_m", buf);
  RecordProperty("mirror_branch_poses", mirror);
}

TEST(Kinematics, MirrorBranchIsTheReflectionThroughThePlaneABC) {
  const Robot& r = paper_robot();
  const Lengths l0{1.400, 1.500, 1.352, 0.903};
  auto w = forward_kinematics(r, l0, Branch::working);
  auto m = forward_kinematics(r, l0, Branch::mirror);
  ASSERT_TRUE(w.ok() && m.ok());
  EXPECT_EQ(branch_of(r, *m), Branch::mirror);
  EXPECT_DOUBLE_EQ(w->phi, m->phi);
  const Lengths lm = inverse_kinematics(r, *m);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(lm[i], l0[i], 1e-12);
  // the plane through A, B, C has normal (0, cos phi, sin phi): u flips, x and v stay
  const double c = std::cos(w->phi), s = std::sin(w->phi);
  EXPECT_NEAR(w->p_OM.y() * c + w->p_OM.z() * s, -(m->p_OM.y() * c + m->p_OM.z() * s), 1e-12);
  EXPECT_NEAR(w->p_OM.x(), m->p_OM.x(), 1e-15);
}

TEST(Kinematics, RoundTripOnTheMirrorBranch) {
  // the service area's poses reflected through the plane of A, B, C
  const Robot& r = paper_robot();
  double worst = 0;
  for (const Pose& q : test::sample_poses(r, 10000, 43)) {
    const Vec3 n(0, std::cos(q.phi), std::sin(q.phi));
    const Pose m{q.p_OM - 2 * n.dot(q.p_OM) * n, q.phi};
    ASSERT_EQ(branch_of(r, m), Branch::mirror);
    auto f = forward_kinematics(r, inverse_kinematics(r, m), Branch::mirror);
    ASSERT_TRUE(f.ok());
    worst = std::max({worst, (f->p_OM - m.p_OM).norm(), std::abs(f->phi - m.phi)});
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(Kinematics, LengthsThatCannotBeAssembled) {
  const Robot& r = paper_robot();
  auto a = forward_kinematics(r, Lengths{1.4, 1.5, 1.352, 3.0});  // link 4 longer than OD + OA
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.error().code, Error::Code::not_assemblable);
  auto b = forward_kinematics(r, Lengths{0.1, 1.5, 1.5, 0.903});  // link 1 cannot reach the others' point
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error().code, Error::Code::not_assemblable);
  auto c = forward_kinematics(r, Lengths{1.4, 0.2, 1.5, 0.903});  // |l2 - l3| > 2 OB
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error().code, Error::Code::not_assemblable);
  auto d = forward_kinematics(r, Lengths{1.4, -1.5, 1.352, 0.903});
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.error().code, Error::Code::invalid_argument);
  auto e = forward_kinematics(r, Lengths{1.4, NAN, 1.352, 0.903});
  ASSERT_FALSE(e.ok());
  EXPECT_EQ(e.error().code, Error::Code::invalid_argument);
}

TEST(Kinematics, JacobianAgainstFiniteDifferences) {
  const Robot& r = paper_robot();
  const double h = 1e-6;
  double worst = 0;
  for (const Pose& q : test::sample_poses(r, 500, 3)) {
    const Mat4 J = jacobian(r, q);
    for (int k = 0; k < 4; ++k) {
      Pose a = q, b = q;
      if (k < 3) a.p_OM[k] += h, b.p_OM[k] -= h;
      else a.phi += h, b.phi -= h;
      const Lengths la = inverse_kinematics(r, a), lb = inverse_kinematics(r, b);
      for (int i = 0; i < 4; ++i) worst = std::max(worst, std::abs((la[i] - lb[i]) / (2 * h) - J(i, k)));
    }
  }
  EXPECT_LT(worst, 1e-8);
}

TEST(Kinematics, InverseJacobianAgainstForwardKinematics) {
  const Robot& r = paper_robot();
  const double h = 1e-6;
  double worst = 0, worst_identity = 0;
  for (const Pose& q : test::sample_poses(r, 500, 4)) {
    auto Ji = inverse_jacobian(r, q);
    if (!Ji) continue;
    worst_identity = std::max(worst_identity, (*Ji * jacobian(r, q) - Mat4::Identity()).cwiseAbs().maxCoeff());
    const Lengths l = inverse_kinematics(r, q);
    for (int k = 0; k < 4; ++k) {
      Lengths a = l, b = l;
      a[k] += h, b[k] -= h;
      auto qa = forward_kinematics(r, a, branch_of(r, q)), qb = forward_kinematics(r, b, branch_of(r, q));
      ASSERT_TRUE(qa.ok() && qb.ok());
      for (int i = 0; i < 3; ++i)
        worst = std::max(worst, std::abs((qa->p_OM[i] - qb->p_OM[i]) / (2 * h) - (*Ji)(i, k)));
      worst = std::max(worst, std::abs((qa->phi - qb->phi) / (2 * h) - (*Ji)(3, k)));
    }
  }
  EXPECT_LT(worst_identity, 1e-9);
  EXPECT_LT(worst, 1e-6);
}

TEST(Kinematics, SingularPosesAreReportedNotDividedThrough) {
  const Robot& r = paper_robot();
  // M in the plane of A, B, C: base coordinate u = 0
  const double phi = 0.2;
  const double x = 0.1, v = 0.4;
  const Pose q{Vec3(x, -v * std::sin(phi), v * std::cos(phi)), phi};
  const Singularity s = singularity(r, q);
  EXPECT_LT(s.gripper, 1e-12);
  EXPECT_TRUE(s.singular);
  auto Ji = inverse_jacobian(r, q);
  ASSERT_FALSE(Ji.ok());
  EXPECT_EQ(Ji.error().code, Error::Code::singular);
  EXPECT_FALSE(pose_rates(r, q, Vec4(0.01, 0, 0, 0)).ok());
  // moving off the plane, the measure grows with the distance
  double prev = 0;
  for (double u : {1e-4, 1e-3, 1e-2, 1e-1}) {
    const Pose p{Vec3(x, u * std::cos(phi) - v * std::sin(phi), u * std::sin(phi) + v * std::cos(phi)), phi};
    const double m = singularity(r, p).gripper;
    EXPECT_GT(m, prev);
    prev = m;
  }
  // link 4 square to A's path: (A - D) . dA/dphi = 0 at phi - psi = pi/2 - ... solved numerically
  double lo = 0.5, hi = 3.0;  // base measure changes sign of (A-D).dA between these tilts
  auto dot = [&](double ph) {
    const Vec3 A = p_OA(r, ph), dA(0, -r.spec.OA * std::cos(ph), -r.spec.OA * std::sin(ph));
    return (A - p_OD(r)).dot(dA);
  };
  ASSERT_LT(dot(lo) * dot(hi), 0);
  for (int k = 0; k < 100; ++k) {
    const double mid = 0.5 * (lo + hi);
    (dot(mid) * dot(lo) > 0 ? lo : hi) = mid;
  }
  const Pose qb{Vec3(0, 1.2, 0.3), lo};
  EXPECT_LT(singularity(r, qb).base, 1e-9);
  EXPECT_TRUE(singularity(r, qb).singular);
  EXPECT_FALSE(inverse_jacobian(r, qb).ok());
}

TEST(Limits, ViolationsByHand) {
  const Robot& r = paper_robot();
  // far forward: links 2 and 3 are both sqrt(OB^2 + 2.5^2) long
  const Pose q{Vec3(0, 2.5, 0), 0.0};
  const auto vs = check_limits(r, q);
  const double l23 = std::hypot(0.3553, 2.5);
  int found = 0;
  for (const auto& v : vs)
    if (v.kind == Violation::Kind::too_long && (v.link == 2 || v.link == 3)) {
      EXPECT_NEAR(v.amount, l23 - 1.75, 1e-12);
      ++found;
    }
  EXPECT_EQ(found, 2);
  // a hinge: at phi = 0 link 2 pointing straight up from B leaves B's cone (60 deg about forward)
  const Pose up{Vec3(0.3553, 0.0, 1.5), 0.0};
  bool hinge_B = false;
  for (const auto& v : check_limits(r, up))
    if (v.kind == Violation::Kind::hinge && v.hinge == HingeId::B) {
      hinge_B = true;
      EXPECT_NEAR(v.value, std::numbers::pi / 2, 1e-12);
      EXPECT_NEAR(v.amount, std::numbers::pi / 2 - std::numbers::pi / 3, 1e-9);
    }
  EXPECT_TRUE(hinge_B);
  // without hinge limits the same pose has none
  const Robot nh = test::without_hinges(r);
  for (const auto& v : check_limits(nh, up)) EXPECT_NE(v.kind, Violation::Kind::hinge);
}

// one type for a pose's and a move's broken limit (issue 24): the origin is told by `during`, each
// origin with its own line, the kinds named as the tool's JSON names them
TEST(Limits, OneViolationTypeForAPoseAndAMove) {
  const Robot& r = paper_robot();
  const auto vs = check_limits(r, Pose{Vec3(0, 2.5, 0), 0.0});
  ASSERT_FALSE(vs.empty());
  for (const auto& v : vs) {
    EXPECT_FALSE(v.during);
    EXPECT_TRUE(std::isfinite(v.value) && std::isfinite(v.limit));
  }
  Violation pose;
  pose.kind = Violation::Kind::too_long, pose.link = 2, pose.value = 1.7823, pose.limit = 1.77, pose.amount = 0.0123;
  EXPECT_EQ(describe(pose), "link 2 too long by 0.0123 m (1.7823 > 1.7700)");
  const Violation move = Violation::of_move(Violation::Kind::too_long, 2, HingeId::A, 0.5, 0.75, 0.0123);
  ASSERT_TRUE(move.during);
  EXPECT_EQ(move.during->t_first, 0.5);
  EXPECT_EQ(move.during->t_worst, 0.75);
  EXPECT_TRUE(std::isnan(move.value) && std::isnan(move.limit));
  EXPECT_EQ(describe(move), "link 2 too long by up to 0.0123 m (from t = 0.500 s, worst at 0.750 s)");
  EXPECT_EQ(describe(Violation::of_move(Violation::Kind::pose, 0, HingeId::A, 1.25, 1.25, 0)),
            "no pose (lengths not assemblable or singular) from t = 1.250 s");
  using K = Violation::Kind;
  const std::pair<K, const char*> names[] = {{K::too_short, "too_short"}, {K::too_long, "too_long"}, {K::hinge, "hinge"},
                                             {K::speed, "speed"}, {K::force, "force"}, {K::pose, "pose"},
                                             {K::assembly, "assembly"}};
  for (const auto& [k, name] : names) EXPECT_STREQ(kind_name(k), name);
}

TEST(Limits, HingeCosinesByHandAndOfALinkOfNoLength) {
  const Robot& r = paper_robot();
  // link 2 pointing straight up from B at phi = 0: its direction (0, 0, 1), in base coordinates too
  const Pose up{Vec3(0.3553, 0.0, 1.5), 0.0};
  const auto cs = hinge_cosines(r, up);
  EXPECT_NEAR(cs[static_cast<int>(HingeId::B)], r.hinge(HingeId::B).axis.z(), 1e-15);
  // M at B: link 2 has no length and no direction, its cosine 0 (not NaN, which every comparison
  // would let pass); the length check flags the link
  const Pose at_B{Vec3(r.spec.OB, 0.0, 0.0), 0.0};
  const auto c0 = hinge_cosines(r, at_B);
  for (double c : c0) EXPECT_TRUE(std::isfinite(c));
  EXPECT_EQ(c0[static_cast<int>(HingeId::B)], 0.0);
  bool short2 = false;
  for (const auto& v : check_limits(r, at_B)) short2 |= v.kind == Violation::Kind::too_short && v.link == 2;
  EXPECT_TRUE(short2);
}

TEST(Kinematics, LinkFrameAgreesWithTheOneAtATimeFunctions) {
  // the shared geometry against jacobian(), singularity(), inverse_jacobian(), inverse_kinematics()
  // and hinge_cosines() (each evaluated on its own), and its velocity terms against finite differences
  const Robot& r = paper_robot();
  for (const Pose& q : test::sample_poses(r, 400, 21)) {
    const LinkFrame f = link_frame(r, q);
    const Lengths l = inverse_kinematics(r, q);
    Singularity sg;
    const Mat4 J = jacobian(r, q, &sg);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(f.l[i], l[i], 1e-14);
    EXPECT_NEAR(f.sing.measure, sg.measure, 1e-14);
    EXPECT_EQ(f.sing.singular, sg.singular);
    const Vec4 qd(0.03, -0.02, 0.05, 0.04);
    EXPECT_LT((length_rates(f, qd) - J * qd).cwiseAbs().maxCoeff(), 1e-14);
    auto Ji = inverse_jacobian(r, q);
    ASSERT_TRUE(Ji.ok());
    const Vec4 ld(0.01, -0.02, 0.015, 0.005);
    const auto qd2 = pose_rates(f, ld);
    ASSERT_TRUE(qd2.ok());
    EXPECT_LT((*qd2 - *Ji * ld).cwiseAbs().maxCoeff(), 1e-12);
    // c(q, qd) = d2l/dt2 along q + qd t (no acceleration), by central differences
    const double h = 1e-4;
    auto along = [&](double t) { return inverse_kinematics(r, Pose{q.p_OM + qd.head<3>() * t, q.phi + qd[3] * t}); };
    const Lengths a = along(-h), b = along(h);
    const Vec4 c = velocity_terms(f, qd);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR((a[i] - 2 * l[i] + b[i]) / (h * h), c[i], 1e-6) << i;
    const auto hc = hinge_cosines(r, q), hf = hinge_cosines(r, f);
    for (int i = 0; i < kHingeCount; ++i) EXPECT_NEAR(hc[i], hf[i], 1e-14);
  }
  // at a singular pose the frame refuses to give rates, as inverse_jacobian() does
  const Pose flat{Vec3(0.1, 0, 0.5), 0.0};  // M in the plane x-z through A, B, C at phi = 0
  const LinkFrame fs = link_frame(r, flat);
  EXPECT_TRUE(fs.sing.singular);
  const auto refused = pose_rates(fs, Vec4(0.01, 0, 0, 0));
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, Error::Code::singular);
  EXPECT_FALSE(inverse_jacobian(r, flat).ok());
}
