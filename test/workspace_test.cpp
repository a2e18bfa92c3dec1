#include "tripod/workspace.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>

#include "../src/roots.hpp"
#include "test_util.hpp"

using namespace tripod;
using tripod::test::paper_robot;

namespace {

// membership straight from the limits, without the arcs: within every limit at tilt phi
bool inside_by_limits(const Robot& r, const Vec3& p, double phi) { return check_limits(r, Pose{p, phi}).empty(); }

struct McEstimate {
  double volume, sigma;
};

// Monte Carlo volume at one tilt, membership from check_limits
McEstimate mc_volume_fixed(const Robot& r, double phi, int n, unsigned seed) {
  const VolumeResult vr = volume(r, phi, 64);
  const Vec3 lo = vr.min - Vec3::Constant(0.05), hi = vr.max + Vec3::Constant(0.05);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  int in = 0;
  for (int k = 0; k < n; ++k) {
    const Vec3 p(lo.x() + (hi.x() - lo.x()) * u(rng), lo.y() + (hi.y() - lo.y()) * u(rng), lo.z() + (hi.z() - lo.z()) * u(rng));
    in += inside_by_limits(r, p, phi);
  }
  const double box = (hi - lo).prod(), f = static_cast<double>(in) / n;
  return {box * f, box * std::sqrt(f * (1 - f) / n)};
}

}  // namespace

TEST(Workspace, VolumeConvergesUnderRefinement) {
  const Robot& r = paper_robot();
  const double reference = volume_at(r, std::nullopt, 1024);
  // the reported error estimate bounds the true error (against a grid four times finer)
  for (int n : {64, 128, 256}) {
    const VolumeResult vr = volume(r, std::nullopt, n);
    EXPECT_LE(std::abs(vr.volume - reference), vr.error_estimate) << "n " << n;
  }
  // the default grid is far inside 0.5 %
  const VolumeResult vr = volume(r);
  EXPECT_LT(vr.error_estimate / vr.volume, 5e-3);
  EXPECT_LT(std::abs(vr.volume - reference) / reference, 1e-3);
}

TEST(Workspace, VolumeAtOneTiltAgainstMonteCarlo) {
  // the arcs against membership by the limits themselves, with and without hinges
  for (const Robot& r : {paper_robot(), test::without_hinges(paper_robot())}) {
    for (double phi : {-0.6, 0.0, 0.323}) {
      const double v = volume_at(r, phi, 512);
      const McEstimate mc = mc_volume_fixed(r, phi, 400000, 11);
      EXPECT_NEAR(v, mc.volume, 4 * mc.sigma) << "phi " << phi << " hinges " << r.spec.hinge_limits;
    }
  }
}

TEST(Workspace, VolumeAtOneTiltDoesNotDependOnTheTilt) {
  // every limit of links 1..3 turns with the base
  const Robot& r = paper_robot();
  const double v0 = volume_at(r, 0.0, 256);
  EXPECT_NEAR(volume_at(r, -0.7, 256), v0, 1e-12);
  EXPECT_NEAR(volume_at(r, 0.4, 256), v0, 1e-12);
  EXPECT_EQ(volume_at(r, 1.0, 256), 0.0);  // outside the tilts link 4 allows
}

TEST(Workspace, UnionVolumeAgainstTiltSampledMonteCarlo) {
  // independent estimate over every tilt: membership by the limits at sampled tilts. Sampling misses
  // points whose window of tilts falls between samples; the miss is first order in the spacing, so
  // two spacings on the same points extrapolate it away.
  const Robot r = test::without_hinges(paper_robot());
  const VolumeResult vr = volume(r, std::nullopt, 256);
  const Vec3 lo = vr.min - Vec3::Constant(0.05), hi = vr.max + Vec3::Constant(0.05);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  const int n = 60000, m = 64;
  int in_coarse = 0, in_fine = 0;
  for (int k = 0; k < n; ++k) {
    const Vec3 p(lo.x() + (hi.x() - lo.x()) * u(rng), lo.y() + (hi.y() - lo.y()) * u(rng), lo.z() + (hi.z() - lo.z()) * u(rng));
    // f: inside at some tilt of the fine scan; c: at some tilt of the coarse one (every other sample)
    bool c = false, f = false;
    for (int j = 0; j <= 2 * m && !c; ++j)
      if (inside_by_limits(r, p, r.phi_range.min + (r.phi_range.max - r.phi_range.min) * j / (2 * m))) {
        f = true;
        c = j % 2 == 0;
      }
    in_coarse += c;
    in_fine += f;
  }
  const double box = (hi - lo).prod();
  const double extrapolated = box * (2.0 * in_fine - in_coarse) / n;
  const double f = static_cast<double>(in_fine) / n;
  const double sigma = box * std::sqrt(f * (1 - f) / n);
  EXPECT_NEAR(vr.volume, extrapolated, 4 * sigma + 0.002 * vr.volume);
  EXPECT_GE(vr.volume, box * in_fine / n - 4 * sigma);  // sampling can only miss
}

TEST(Workspace, ContainsAgreesWithTheLimitsAtOneTilt) {
  const Robot& r = paper_robot();
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> ux(-1.3, 1.3), uy(-0.2, 1.9), uz(-1.4, 1.8), up(r.phi_range.min, r.phi_range.max);
  int inside = 0;
  for (int k = 0; k < 200000; ++k) {
    const Vec3 p(ux(rng), uy(rng), uz(rng));
    const double phi = up(rng);
    const bool a = contains(r, p, phi), b = inside_by_limits(r, p, phi);
    inside += b;
    ASSERT_EQ(a, b) << p.transpose() << " phi " << phi;
  }
  EXPECT_GT(inside, 5000);
}

// The bracketed Newton root finder (src/roots.hpp, the ends of hinge A's arcs): roots known in closed
// form to rounding; a root where the derivative vanishes (a triple root, which it approaches by halving
// and Newton's linear steps); a step that would leave the bracket (atan from afar); and a derivative of
// the wrong sign, from which the bracket alone still brings it to the root.
TEST(Workspace, TheBracketedNewtonMethodFindsItsRoots) {
  using detail::newton_bracketed;
  auto with = [](auto f, auto d) { return [=](double x) { return std::pair{f(x), d(x)}; }; };
  // cos x = x (the Dottie number), from either end
  const auto dottie = with([](double x) { return std::cos(x) - x; }, [](double x) { return -std::sin(x) - 1; });
  EXPECT_NEAR(newton_bracketed(dottie, 0, 1, 1, std::cos(1.0) - 1), 0.7390851332151607, 2e-16);
  EXPECT_NEAR(newton_bracketed(dottie, 0.7, 1.4, std::cos(0.7) - 0.7, std::cos(1.4) - 1.4), 0.7390851332151607, 2e-16);
  // x^2 = 2
  const auto root2 = with([](double x) { return x * x - 2; }, [](double x) { return 2 * x; });
  EXPECT_NEAR(newton_bracketed(root2, 1, 2, -1, 2), std::sqrt(2.0), 3e-16);
  // (x - 1)^3: f' = 0 at the root
  const auto triple = with([](double x) { return (x - 1) * (x - 1) * (x - 1); }, [](double x) { return 3 * (x - 1) * (x - 1); });
  EXPECT_NEAR(newton_bracketed(triple, 0, 3, -1, 8), 1.0, 1e-5);
  // atan: Newton from x = 10 lands far outside [-1, 10]
  const auto at = with([](double x) { return std::atan(x); }, [](double x) { return 1 / (1 + x * x); });
  EXPECT_NEAR(newton_bracketed(at, -1, 10, std::atan(-1.0), std::atan(10.0)), 0.0, 1e-14);
  // a derivative of the wrong sign: every step leaves the bracket
  const auto wrong = with([](double x) { return x * x - 2; }, [](double x) { return -2 * x; });
  EXPECT_NEAR(newton_bracketed(wrong, 1, 2, -1, 2), std::sqrt(2.0), 1e-13);
}

TEST(Workspace, FeasibleTiltsAgainstScan) {
  // inside every reported window the limits hold; outside them they fail
  const Robot& r = paper_robot();
  std::mt19937_64 rng(10);
  std::uniform_real_distribution<double> ux(-1.2, 1.2), uy(0, 1.8), uz(-1.3, 1.7);
  int checked = 0;
  for (int k = 0; k < 3000; ++k) {
    const Vec3 p(ux(rng), uy(rng), uz(rng));
    const IntervalSet f = feasible_phi(r, p);
    for (int j = 0; j <= 400; ++j) {
      const double phi = r.phi_range.min + (r.phi_range.max - r.phi_range.min) * j / 400;
      bool near_end = false;
      for (const auto& iv : f) near_end |= std::abs(phi - iv.lo) < 1e-9 || std::abs(phi - iv.hi) < 1e-9;
      if (near_end) continue;
      ASSERT_EQ(f.contains(phi), inside_by_limits(r, p, phi)) << p.transpose() << " phi " << phi;
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000000);
}

TEST(Workspace, ReasonsForPointsOutside) {
  const Robot& r = paper_robot();
  // the paper's target: link 3 too long, whatever the tilt
  const Vec3 Mk(0.3, 1.5, -0.7);
  const Membership m = classify(r, Mk);
  EXPECT_FALSE(m.inside);
  ASSERT_EQ(m.reasons.size(), 1u);
  EXPECT_EQ(m.reasons[0].kind, Violation::Kind::too_long);
  EXPECT_EQ(m.reasons[0].link, 3);
  EXPECT_NEAR(m.reasons[0].amount, (Mk - Vec3(-0.3553, 0, 0)).norm() - 1.75, 1e-12);
  // a point behind the tilt axis
  const Membership b = classify(r, Vec3(0, -1.0, 0.5));
  EXPECT_FALSE(b.inside);
  EXPECT_FALSE(b.reasons.empty());
  // a fixed tilt outside link 4's range: link 4 is reported
  const Membership c = classify(r, Vec3(-0.297, 1.117, 0.759), 0.8);
  EXPECT_FALSE(c.inside);
  EXPECT_TRUE(c.phi_out_of_range);
  bool link4 = false;
  for (const auto& v : c.reasons) link4 |= v.link == 4;
  EXPECT_TRUE(link4);
  // the initial reading is inside
  EXPECT_TRUE(classify(r, Vec3(-0.297, 1.117, 0.7595)).inside);
}

TEST(Workspace, BoundaryMeshIsClosedAndEnclosesTheVolume) {
  const Robot& r = paper_robot();
  const Mesh mesh = boundary_mesh(r, std::nullopt, 48);
  ASSERT_GT(mesh.triangles.size(), 1000u);
  // every edge is shared by exactly two triangles, once in each direction
  std::map<std::pair<int, int>, int> directed;
  for (const auto& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) directed[{t[k], t[(k + 1) % 3]}]++;
  int bad = 0;
  for (const auto& [e, count] : directed) bad += count != 1 || directed.count({e.second, e.first}) != 1;
  EXPECT_EQ(bad, 0);
  // the divergence theorem: the enclosed volume, positive for outward normals
  double v = 0;
  for (const auto& t : mesh.triangles)
    v += mesh.vertices[t[0]].dot(mesh.vertices[t[1]].cross(mesh.vertices[t[2]])) / 6;
  const double exact = volume(r).volume;
  EXPECT_NEAR(v, exact, 0.02 * exact);
  // the vertices lie on the boundary: inside a hair inwards, outside a hair outwards is not checked
  // directly; each is within bisection precision of a point that is inside
  const VolumeResult vr = volume(r, std::nullopt, 64);
  const double h = (vr.max - vr.min).maxCoeff() / 44;
  int off = 0;
  for (size_t i = 0; i < mesh.vertices.size(); i += 37) {
    const Vec3& p = mesh.vertices[i];
    bool in = false, out = false;
    for (int d = 0; d < 3; ++d)
      for (double s : {-1.0, 1.0}) {
        Vec3 q = p;
        q[d] += s * h * 1e-3;
        (contains(r, q) ? in : out) = true;
      }
    off += !(in && out);
  }
  EXPECT_EQ(off, 0);
}

TEST(Workspace, SectionCurvesAreClosedAndBoundTheSectionArea) {
  const Robot& r = paper_robot();
  const Section s = section(r, std::nullopt, 'z', 0.0, 200);
  ASSERT_FALSE(s.curves.empty());
  double area = 0;
  for (const auto& c : s.curves) {
    ASSERT_GT(c.size(), 3u);
    EXPECT_LT((c.front() - c.back()).norm(), 1e-12);  // closed
    for (size_t i = 0; i + 1 < c.size(); ++i) {
      EXPECT_NEAR(c[i].z(), 0.0, 1e-15);
      area += c[i].x() * c[i + 1].y() - c[i + 1].x() * c[i].y();
    }
  }
  area = std::abs(area) / 2;  // one outer curve here; holes would subtract with opposite winding
  // the section's area by sampling membership on a fine grid
  const VolumeResult vr = volume(r, std::nullopt, 64);
  const int n = 600;
  int in = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      in += contains(r, Vec3(vr.min.x() + (vr.max.x() - vr.min.x()) * (i + 0.5) / n,
                             vr.min.y() + (vr.max.y() - vr.min.y()) * (j + 0.5) / n, 0.0));
  const double grid_area = in * (vr.max.x() - vr.min.x()) * (vr.max.y() - vr.min.y()) / (n * n);
  EXPECT_NEAR(area, grid_area, 0.01 * grid_area);
}

TEST(Workspace, NearestPointOfThePapersTarget) {
  const Robot& r = paper_robot();
  const Vec3 Mk(0.3, 1.5, -0.7), C(-0.3553, 0, 0);
  auto p = nearest_point(r, Mk);
  ASSERT_TRUE(p.ok());
  EXPECT_TRUE(contains(r, *p));
  // only link 3 is too long, so the nearest point is Mk pulled towards C onto l3 = 1.75
  const Vec3 expect = C + (Mk - C).normalized() * 1.75;
  EXPECT_TRUE(contains(r, expect - (Mk - C).normalized() * 1e-9));
  EXPECT_NEAR((*p - Mk).norm(), (expect - Mk).norm(), 1e-6);
  EXPECT_LT((*p - expect).norm(), 1e-3);
}

TEST(Workspace, NearestPointAgainstSampledInsidePoints) {
  const Robot& r = paper_robot();
  const auto inside = test::sample_poses(r, 20000, 21);
  std::mt19937_64 rng(22);
  std::uniform_real_distribution<double> ux(-1.6, 1.6), uy(-0.5, 2.2), uz(-1.7, 2.0);
  for (int k = 0; k < 30; ++k) {
    const Vec3 P(ux(rng), uy(rng), uz(rng));
    if (contains(r, P)) continue;
    auto p = nearest_point(r, P);
    ASSERT_TRUE(p.ok());
    EXPECT_TRUE(contains(r, *p));
    double best = 1e300;
    for (const Pose& q : inside) best = std::min(best, (q.p_OM - P).norm());
    EXPECT_LE((*p - P).norm(), best + 1e-9) << P.transpose();
  }
}

TEST(Workspace, TheServiceAreaIsTheWorkingAssemblys) {
  // the paper's initial reading on the mirror branch: the same lengths, behind the base
  const Robot nh = test::without_hinges(paper_robot());
  const Lengths l0{1.4, 1.5, 1.352, 0.903};
  const auto w = forward_kinematics(nh, l0, Branch::working), m = forward_kinematics(nh, l0, Branch::mirror);
  ASSERT_TRUE(w.ok() && m.ok());
  EXPECT_NEAR(m->p_OM.x(), -0.297, 1e-3);
  EXPECT_NEAR(m->p_OM.y(), -1.349, 1e-3);
  EXPECT_NEAR(m->p_OM.z(), -0.066, 1e-3);
  EXPECT_TRUE(contains(nh, w->p_OM));
  EXPECT_FALSE(contains(nh, m->p_OM));  // the lengths are within their ranges, the machine is not there
  const Membership mm = classify(nh, m->p_OM);
  EXPECT_FALSE(mm.inside);
  EXPECT_FALSE(mm.reasons.empty());
  // at its own tilt, the assembly is its only fault
  const Membership m0 = classify(nh, m->p_OM, m->phi);
  ASSERT_EQ(m0.reasons.size(), 1u);
  EXPECT_EQ(m0.reasons[0].kind, Violation::Kind::assembly);
  EXPECT_NEAR(m0.reasons[0].amount, std::abs(m->p_OM.y() * std::cos(m->phi) + m->p_OM.z() * std::sin(m->phi)), 1e-12);
  // a machine assembled the other way round: the other way round
  Robot mirrored = nh;
  mirrored.spec.assembly = Branch::mirror;
  EXPECT_TRUE(contains(mirrored, m->p_OM));
  EXPECT_FALSE(contains(mirrored, w->p_OM));
  // the two branches are mirror images: the same volume, and at one tilt no point in both (over
  // every tilt they overlap: the base turns)
  const double vw = volume(nh).volume, vm = volume(mirrored).volume;
  EXPECT_NEAR(vm, vw, 1e-9 * vw);
  for (const Pose& q : test::sample_poses(nh, 2000, 31)) {
    ASSERT_EQ(branch_of(nh, q), Branch::working);
    EXPECT_TRUE(contains(nh, q.p_OM, q.phi));
    EXPECT_FALSE(contains(mirrored, q.p_OM, q.phi));
  }
}

TEST(Workspace, WorkingBranchVolumeOfTheLengthsAloneAgainstMonteCarlo) {
  // independent of the arcs: at a uniform x, a point uniform over the ring that links 2 and 3 alone
  // allow there (rho^2 in a window written out here, theta uniform), weighted by the ring's area; inside
  // when some tilt of a fine scan puts every length in its range with M in front of the base (inverse
  // kinematics and the branch's sign straight from the pose); the scan's miss extrapolated away as above
  const Robot r = test::without_hinges(paper_robot());
  const double OB = r.spec.OB;
  const Range L2 = r.length(2), L3 = r.length(3);
  const double x_lo = std::max(OB - L2.max, -OB - L3.max), x_hi = std::min(OB + L2.max, -OB + L3.max);
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(0, 1);
  const int n = 3000000, m = 48;
  double sum_f = 0, sum_c = 0, sum_f2 = 0;
  for (int k = 0; k < n; ++k) {
    const double x = x_lo + (x_hi - x_lo) * u(rng);
    const double d2 = (x - OB) * (x - OB), d3 = (x + OB) * (x + OB);
    const double lo = std::max({L2.min * L2.min - d2, L3.min * L3.min - d3, 0.0});
    const double hi = std::min(L2.max * L2.max - d2, L3.max * L3.max - d3);
    if (!(hi > lo)) continue;
    const double w = M_PI * (hi - lo);  // the ring's area [m^2]
    const double rho = std::sqrt(lo + (hi - lo) * u(rng)), th = 2 * M_PI * u(rng);
    const Vec3 p(x, rho * std::cos(th), rho * std::sin(th));
    bool c = false, f = false;
    for (int j = 0; j <= 2 * m && !c; ++j) {
      const Pose q{p, r.phi_range.min + (r.phi_range.max - r.phi_range.min) * j / (2 * m)};
      const Lengths l = inverse_kinematics(r, q);
      bool ok = branch_of(r, q) == Branch::working;
      for (int i = 0; i < 4 && ok; ++i) ok = l[i] >= r.spec.length[i].min && l[i] <= r.spec.length[i].max;
      if (ok) f = true, c = j % 2 == 0;
    }
    sum_f += f ? w : 0, sum_f2 += f ? w * w : 0, sum_c += c ? w : 0;
  }
  const double len = x_hi - x_lo;
  const double fine = len * sum_f / n, coarse = len * sum_c / n, extrapolated = 2 * fine - coarse;
  const double sigma = len * std::sqrt((sum_f2 / n - (sum_f / n) * (sum_f / n)) / n);
  const double v = volume(r, std::nullopt, 512).volume;
  RecordProperty("volume_m3", std::to_string(v));
  RecordProperty("monte_carlo_m3", std::to_string(extrapolated));
  EXPECT_LT(4 * sigma, 0.005 * v);  // the estimate is fine enough for the 0.5 % asked
  EXPECT_NEAR(v, extrapolated, 0.005 * v);
  EXPECT_GE(v, fine - 4 * sigma);   // sampling tilts can only miss
  EXPECT_NEAR(v, 2.3976, 0.0005);   // (half the 4.7771 m^3 that both branches would give)
}

TEST(Workspace, HingeLimitsOnlyShrinkTheServiceArea) {
  const Robot& r = paper_robot();
  const Robot nh = test::without_hinges(r);
  EXPECT_LT(volume(r).volume, volume(nh).volume);
  for (const Pose& q : test::sample_poses(r, 2000, 30)) EXPECT_TRUE(contains(nh, q.p_OM));
}
