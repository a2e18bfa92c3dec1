// The certified whole-move check (certify.hpp) against what it certifies: the rounding of its interval
// arithmetic against long double, its bounds against the move's own samples (Trajectory::at, dynamics,
// limits: the per-sample reference code), and its verdicts against dense sampling around every peak.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <random>
#include <set>

#include "../src/enclosure.hpp"
#include "../src/enclosure_lanes.hpp"
#include "test_util.hpp"
#include "tripod/certify.hpp"
#include "tripod/planner.hpp"
#include "tripod/topp.hpp"

using namespace tripod;

namespace {

// ---------------------------------------------------------------------------------------------
// the reference: one instant of a move, by the per-sample code

struct Margins {
  bool ok = false;                       // a pose, not singular, finite forces
  std::array<double, 4> l{}, ld{}, F{};
  std::array<double, kHingeCount> cosine{};
  double u = 0, measure = 0;
  // every limit's margin (>= 0 kept), and which kind it is
  struct M {
    Violation::Kind kind;
    int link;
    double value;
  };
  std::vector<M> margins;
};

Margins at(const Robot& r, const Trajectory& tr, double payload, double t) {
  using K = Violation::Kind;
  Margins m;
  LinkFrame f;
  const MotionState s = tr.at(t, &f);
  if (!s.ok) return m;
  auto F = inverse_dynamics(r, f, s.qdd, payload);
  if (!F) return m;
  m.ok = true;
  const auto cs = hinge_cosines(r, f);
  m.u = s.q.p_OM.y() * std::cos(s.q.phi) + s.q.p_OM.z() * std::sin(s.q.phi);
  m.measure = f.sing.measure;
  for (int h = 0; h < kHingeCount; ++h) m.cosine[h] = cs[h];
  for (int i = 0; i < 4; ++i) {
    m.l[i] = s.l[i], m.ld[i] = s.ld[i], m.F[i] = (*F)[i];
    m.margins.push_back({K::too_short, i + 1, s.l[i] - r.spec.length[i].min});
    m.margins.push_back({K::too_long, i + 1, r.spec.length[i].max - s.l[i]});
    m.margins.push_back({K::speed, i + 1, speed_limit(r, (*F)[i], s.ld[i]) - std::abs(s.ld[i])});
    m.margins.push_back({K::force, i + 1, r.spec.force_max - std::abs((*F)[i])});
  }
  if (r.spec.hinge_limits)
    for (int h = 0; h < kHingeCount; ++h)
      if (r.hinge_active(static_cast<HingeId>(h)))
        m.margins.push_back({K::hinge, hinge_link(static_cast<HingeId>(h)), cs[h] - r.spec.hinge[h].cos_half_angle});
  m.margins.push_back({K::assembly, 0, r.spec.assembly == Branch::working ? m.u : -m.u});
  m.margins.push_back({K::pose, 0, m.measure - r.spec.singularity_threshold});
  return m;
}

// The least margin of every limit over the move: on a grid of `coarse` [s], then at 1e-5 s over two
// grid steps either side of every local minimum of every margin (and of the rates' peaks). Reports
// the worst (value < 0: broken), its instant and its kind.
struct Dense {
  double worst = 1e300, t = 0;
  Violation::Kind kind = Violation::Kind::pose;
  int link = 0;
  int samples = 0;
};
Dense dense(const Robot& r, const Trajectory& tr, double payload, double coarse = 1e-3) {
  Dense d;
  const double T = tr.duration();
  const int n = std::max(2, static_cast<int>(std::ceil(T / coarse)));
  std::vector<Margins> grid(n + 1);
  auto take = [&](const Margins& m, double t) {
    ++d.samples;
    if (!m.ok) {
      if (d.worst > -1) d.worst = -1, d.t = t, d.kind = Violation::Kind::pose, d.link = 0;
      return;
    }
    for (const auto& x : m.margins)
      if (x.value < d.worst) d.worst = x.value, d.t = t, d.kind = x.kind, d.link = x.link;
  };
  for (int k = 0; k <= n; ++k) {
    const double t = std::min(T, k * T / n);
    grid[k] = at(r, tr, payload, t);
    take(grid[k], t);
  }
  // the local minima of each margin on the grid
  const size_t count = grid[0].margins.size();
  std::vector<int> around;
  for (int k = 0; k <= n; ++k) {
    if (!grid[k].ok || grid[k].margins.size() != count) {
      around.push_back(k);
      continue;
    }
    for (size_t j = 0; j < count; ++j) {
      const double v = grid[k].margins[j].value;
      const bool left = k == 0 || !grid[k - 1].ok || grid[k - 1].margins[j].value >= v;
      const bool right = k == n || !grid[k + 1].ok || grid[k + 1].margins[j].value >= v;
      if (left && right) {
        around.push_back(k);
        break;
      }
    }
  }
  std::sort(around.begin(), around.end());
  around.erase(std::unique(around.begin(), around.end()), around.end());
  const double step = 1e-5;
  for (int k : around) {
    const double a = std::max(0.0, (k - 2) * T / n), b = std::min(T, (k + 2) * T / n);
    for (double t = a; t <= b; t += step) take(at(r, tr, payload, t), t);
  }
  return d;
}

// ---------------------------------------------------------------------------------------------
// seeded moves: a start inside the service area and a target a short way off

struct Move {
  Lengths l0;
  Vec3 target;
  double payload;
};
std::vector<Move> moves(const Robot& r, int count, unsigned seed) {
  std::mt19937_64 rng(seed);
  const auto poses = test::sample_poses(r, 10 * count, seed);
  std::uniform_real_distribution<double> u(-1, 1), load(0, 15);
  std::vector<Move> out;
  for (size_t k = 0; k < poses.size() && static_cast<int>(out.size()) < count; ++k) {
    const Vec3 step(u(rng), u(rng), u(rng));
    const Vec3 target = poses[k].p_OM + 0.35 * step;
    const double payload = load(rng);
    // keep the moves whose target the machine reaches and holds with the payload
    PositioningOptions po;
    po.hold_payload = payload;
    auto pos = position(r, inverse_kinematics(r, poses[k]), target, po);
    if (!pos || !pos->reachable) continue;
    // ... from a start that holds it too (a machine at rest there)
    auto F0 = inverse_dynamics(r, poses[k], Vec4::Zero(), payload);
    if (!F0 || F0->cwiseAbs().maxCoeff() > 0.9 * r.spec.force_max) continue;
    out.push_back({inverse_kinematics(r, poses[k]), target, payload});
  }
  return out;
}

// whether the one-sample code confirms certificate c's witness: no pose there, or c's limit broken
bool witnessed(const Robot& r, const Trajectory& tr, double payload, const Certificate& c) {
  const Margins m = at(r, tr, payload, c.t);
  bool confirmed = !m.ok;
  for (const auto& x : m.margins) confirmed |= x.kind == c.kind && x.link == c.link && x.value < 0;
  return confirmed;
}

Trajectory make(const Robot& r, const Plan& p, double T) {
  if (p.law == Law::link_sine) return Trajectory::link_space(r, p.l0, p.lk, T);
  return Trajectory::line(r, p.law, p.q0, p.qk, T);
}

const Law kLaws[] = {Law::link_sine, Law::line_cubic, Law::line_soft};

}  // namespace

// ---------------------------------------------------------------------------------------------

TEST(Enclosure, ContainsTheExactResults) {
  using detail::Enc;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-3, 3), e(-20, 20);
  auto draw = [&] { return u(rng) * std::pow(10.0, std::round(e(rng)) / 4); };
  auto holds = [](const Enc& x, long double v) { return x.lo <= v && v <= x.hi; };
  int missed_plain = 0;
  for (int k = 0; k < 20000; ++k) {
    const double a = draw(), b = draw(), c = std::abs(draw());
    const long double A = a, B = b, C = c;
    ASSERT_TRUE(holds(Enc(a) + Enc(b), A + B)) << a << " + " << b;
    ASSERT_TRUE(holds(Enc(a) - Enc(b), A - B)) << a << " - " << b;
    ASSERT_TRUE(holds(Enc(a) * Enc(b), A * B)) << a << " * " << b;
    ASSERT_TRUE(holds(Enc(a) / Enc(b), A / B)) << a << " / " << b;
    ASSERT_TRUE(holds(sqrt(Enc(c)), std::sqrt(C))) << "sqrt " << c;
    ASSERT_TRUE(holds(sqr(Enc(a)), A * A)) << a;
    const double x = u(rng) * 4;
    ASSERT_TRUE(holds(sin(Enc(x)), std::sin(static_cast<long double>(x)))) << "sin " << x;
    ASSERT_TRUE(holds(cos(Enc(x)), std::cos(static_cast<long double>(x)))) << "cos " << x;
    // over an interval: the interval's values at random points inside
    const Enc I{std::min(a, b), std::max(a, b)};
    const Enc J{-std::abs(c) - 1, std::abs(c) + 1};
    for (int j = 0; j < 4; ++j) {
      // points of the intervals (long double sums of far-apart doubles round: kept inside)
      const long double p = std::clamp<long double>(I.lo + (static_cast<long double>(I.hi) - I.lo) * (j / 3.0L), I.lo, I.hi);
      const long double q = std::clamp<long double>(J.lo + (static_cast<long double>(J.hi) - J.lo) * (j / 3.0L), J.lo, J.hi);
      ASSERT_TRUE(holds(I * J, p * q));
      ASSERT_TRUE(holds(sqr(I), p * p));
      ASSERT_TRUE(holds(abs(I), std::fabs(p)));
      const double x1 = x + 2.1;
      const long double w = std::min<long double>(x + j * 0.7L, x1);
      ASSERT_TRUE(holds(sin(Enc(x, x1)), std::sin(w))) << x << " " << j;
      ASSERT_TRUE(holds(cos(Enc(x, x1)), std::cos(w))) << x << " " << j;
    }
    // what the outward rounding is for: the nearest double misses the exact result
    missed_plain += static_cast<long double>(a * b) != A * B;
  }
  EXPECT_GT(missed_plain, 1000);
  // an interval holding 0 divides into everything; a NaN stays unknown
  EXPECT_EQ((Enc(1.0) / Enc(-1.0, 1.0)).lo, -INFINITY);
  EXPECT_FALSE(sqrt(Enc(NAN, NAN)).lo >= 0);
  // an unknown bound makes the result unknown, never a finite bound that holds nothing
  // ([1, ?] times -1 is [?, -1]: min and max alone would answer [-1, -1])
  for (const Enc& r : {Enc(1.0, NAN) * Enc(-1.0), Enc(1.0, NAN) * -1.0, Enc(1.0) / Enc(-2.0, NAN), sqr(Enc(-1.0, NAN)),
                       abs(Enc(-2.0, NAN)), Enc(NAN, 1.0) * Enc(2.0, 3.0)})
    EXPECT_TRUE(r.unknown()) << r.lo << " " << r.hi;
}

// The enclosures in SIMD lanes (enclosure_lanes.hpp) against the scalar ones, operation by operation:
// bit for bit (a NaN bound for a NaN bound), on intervals of every kind the check can meet and some it
// should not: ordinary, holding 0, touching it with either zero, tiny, huge, infinite, with a NaN
// bound, inverted. Compiled for AVX-512, as the check's look is, and run where the processor has it;
// and for the baseline.
constexpr int kLaneOps = 20;
void lane_ops_body(const detail::EncL& a, const detail::EncL& b, const detail::Enc& e, double k, const detail::Lane& kl,
                   detail::EncL* out) {
  using detail::Enc;
  out[0] = a + b, out[1] = a - b, out[2] = -a, out[3] = a + k, out[4] = k - a, out[5] = a - k;
  out[6] = a * k, out[7] = a * b, out[8] = a / b, out[9] = inv(a), out[10] = sqr(a), out[11] = sqrt(a);
  out[12] = abs(a), out[13] = clamp(a, 0.0, 1.0), out[14] = a * e, out[15] = e - a, out[16] = a + e;
  out[17] = sin(a), out[18] = cos(a), out[19] = a * kl;
}
detail::Enc lane_op_scalar(int op, const detail::Enc& a, const detail::Enc& b, const detail::Enc& e, double k, double kl) {
  using detail::Enc;
  switch (op) {
    case 0: return a + b;
    case 1: return a - b;
    case 2: return -a;
    case 3: return a + k;
    case 4: return k - a;
    case 5: return a - k;
    case 6: return a * k;
    case 7: return a * b;
    case 8: return a / b;
    case 9: return Enc(1.0) / a;
    case 10: return sqr(a);
    case 11: return sqrt(a);
    case 12: return abs(a);
    case 13: return clamp(a, 0.0, 1.0);
    case 14: return a * e;
    case 15: return e - a;
    case 16: return a + e;
    case 17: return sin(a);
    case 18: return cos(a);
    default: return a * kl;
  }
}
__attribute__((flatten)) void lane_ops_base(const detail::EncL& a, const detail::EncL& b, const detail::Enc& e, double k,
                                            const detail::Lane& kl, detail::EncL* out) {
  lane_ops_body(a, b, e, k, kl, out);
}
#if defined(__x86_64__)
__attribute__((flatten, target("arch=x86-64-v4"))) void lane_ops_v4(const detail::EncL& a, const detail::EncL& b,
                                                                    const detail::Enc& e, double k, const detail::Lane& kl,
                                                                    detail::EncL* out) {
  lane_ops_body(a, b, e, k, kl, out);
}
#endif

TEST(Enclosure, InLanesTheyAreTheScalarOnesBitForBit) {
  using detail::Enc;
  using detail::EncL;
  std::mt19937_64 rng(17);
  const double inf = INFINITY, nan = NAN;
  const double special[] = {0.0, -0.0, 1e-300, -1e-300, 0x1p-1022, -0x1p-1022, 1.0, -1.0, 0.5, -2.5, 1e300, -1e300, inf, -inf, nan};
  std::uniform_real_distribution<double> u(-3, 3), e10(-6, 6);
  std::uniform_int_distribution<int> pick(0, 30);
  auto value = [&] {
    const int i = pick(rng);
    return i < 15 ? special[i] : u(rng) * std::pow(10.0, std::round(e10(rng)));
  };
  auto interval = [&] {
    double a = value(), b = value();
    if (pick(rng) < 26 && a > b) std::swap(a, b);  // (mostly ordered; some inverted)
    if (pick(rng) < 3) b = a;                      // a point
    return Enc(a, b);
  };
  auto same = [](double x, double y) { return (std::isnan(x) && std::isnan(y)) || std::memcmp(&x, &y, sizeof x) == 0; };
  const detail::FlushTiny flush;
  int compared = 0;
  using Ops = void (*)(const EncL&, const EncL&, const Enc&, double, const detail::Lane&, EncL*);
  std::vector<std::pair<const char*, Ops>> builds{{"baseline", lane_ops_base}};
#if defined(__x86_64__)
  if (__builtin_cpu_supports("x86-64-v4")) builds.emplace_back("x86-64-v4", lane_ops_v4);
#endif
  for (const auto& [name, ops] : builds)
    for (int round = 0; round < 3000; ++round) {
      EncL a, b;
      Enc as[detail::kLanes], bs[detail::kLanes];
      for (int i = 0; i < detail::kLanes; ++i) as[i] = interval(), bs[i] = interval(), a.set(i, as[i]), b.set(i, bs[i]);
      const Enc e = interval();
      const double k = value();
      detail::Lane kl;  // a factor per lane, none NaN (a sign most often)
      for (int i = 0; i < detail::kLanes; ++i) {
        const double v = pick(rng) < 20 ? (pick(rng) < 15 ? 1.0 : -1.0) : value();
        kl[i] = std::isnan(v) ? 2.0 : v;
      }
      EncL out[kLaneOps];
      ops(a, b, e, k, kl, out);
      for (int op = 0; op < kLaneOps; ++op)
        for (int i = 0; i < detail::kLanes; ++i) {
          const Enc want = lane_op_scalar(op, as[i], bs[i], e, k, kl[i]), got = out[op].lane(i);
          ASSERT_TRUE(same(got.lo, want.lo) && same(got.hi, want.hi))
              << name << ", operation " << op << " on [" << as[i].lo << ", " << as[i].hi << "] and [" << bs[i].lo << ", "
              << bs[i].hi << "], e [" << e.lo << ", " << e.hi << "], k " << k << ": [" << got.lo << ", " << got.hi
              << "], the scalar [" << want.lo << ", " << want.hi << "]";
          ++compared;
        }
    }
  std::printf("[ lanes    ] %d operations the same in lanes as one at a time (%zu builds)\n", compared, builds.size());
}

// The timing's rates over a sub-interval of tau as the check encloses them, against each law's s' and
// s'' written here from their formulas and sampled densely (and at their turning points): every sample
// inside, and for the line laws the enclosure no wider than the samples' range by more than 1e-9 (the
// plain extension of line-soft's s' over [3/8, 1/2] is [0.59, 3.75] about the true [1.65, 1.875]).
TEST(Certify, TheTimingsRatesHoldEverySampleAndLittleMore) {
  const double pi = std::numbers::pi;
  auto rates = [&](Law l, double t) -> std::pair<double, double> {
    switch (l) {
      case Law::link_sine: return {1 - std::cos(2 * pi * t), 2 * pi * std::sin(2 * pi * t)};
      case Law::line_cubic: return {6 * t * (1 - t), 6 - 12 * t};
      default: return {30 * t * t * (1 - t) * (1 - t), 60 * t * (1 - t) * (1 - 2 * t)};
    }
  };
  const double turning[] = {0.5, (3 - std::sqrt(3.0)) / 6, (3 + std::sqrt(3.0)) / 6, 0.25, 0.75};
  std::mt19937_64 rng(29);
  std::uniform_real_distribution<double> u01(0, 1);
  std::vector<std::pair<double, double>> spans;
  for (int k = 0; k < 300; ++k) {
    const double w = std::pow(10.0, -3 * u01(rng)), a = (1 - w) * u01(rng);
    spans.emplace_back(a, a + w);
  }
  for (double c : turning)
    for (double w : {0.01, 0.05, 0.12, 0.3}) spans.emplace_back(std::max(0.0, c - w), std::min(1.0, c + w * 0.7));
  for (int k = 0; k < 8; ++k) spans.emplace_back(k / 8.0, (k + 1) / 8.0);
  int checked = 0;
  for (Law l : {Law::link_sine, Law::line_cubic, Law::line_soft})
    for (const auto& [a, b] : spans) {
      const auto e = detail::timing_rates(l, a, b);
      double lo1 = 1e300, hi1 = -1e300, lo2 = 1e300, hi2 = -1e300;
      auto take = [&](double t) {
        const auto [v1, v2] = rates(l, t);
        lo1 = std::min(lo1, v1), hi1 = std::max(hi1, v1), lo2 = std::min(lo2, v2), hi2 = std::max(hi2, v2);
      };
      for (int j = 0; j <= 2000; ++j) take(a + (b - a) * j / 2000);
      for (double c : turning)
        if (c > a && c < b) take(c);
      // (the samples in double, within 1e-13 of the true values)
      EXPECT_LE(e[0], lo1 + 1e-13) << law_name(l) << " s' over [" << a << ", " << b << "]";
      EXPECT_GE(e[1], hi1 - 1e-13) << law_name(l) << " s' over [" << a << ", " << b << "]";
      EXPECT_LE(e[2], lo2 + 1e-13) << law_name(l) << " s'' over [" << a << ", " << b << "]";
      EXPECT_GE(e[3], hi2 - 1e-13) << law_name(l) << " s'' over [" << a << ", " << b << "]";
      // (link-sine's rates come from the sine's and cosine's enclosures, which near a whole period err
      // towards holding an extreme: only held to their samples here)
      if (l != Law::link_sine) {
        EXPECT_LE(lo1 - e[0] + e[1] - hi1, 1e-9) << law_name(l) << " s' over [" << a << ", " << b << "]";
        EXPECT_LE(lo2 - e[2] + e[3] - hi2, 1e-9) << law_name(l) << " s'' over [" << a << ", " << b << "]";
      }
      ++checked;
    }
  EXPECT_EQ(checked, 3 * static_cast<int>(spans.size()));
}

// every sample of the move within the bounds of any sub-interval that holds it; narrow sub-intervals
// give narrow bounds
TEST(Certify, APayloadItCannotCheckIsRefusedNotUndecided) {
  const Robot& r = test::paper_robot();
  const auto ms = moves(r, 1, 3);
  PlanOptions o;
  o.law = Law::link_sine, o.payload = ms[0].payload, o.T = 8, o.find_least_T = false;
  auto p = plan(r, ms[0].l0, ms[0].target, o);
  ASSERT_TRUE(p.ok());
  for (double bad : {-1.0, std::nan(""), HUGE_VAL}) {
    const auto c = certify(r, p->trajectory, bad);
    ASSERT_FALSE(c.ok()) << bad;
    EXPECT_EQ(c.error().code, Error::Code::invalid_argument);
    EXPECT_NE(c.error().message.find("payload"), std::string::npos) << c.error().message;
  }
  const auto ok = certify(r, p->trajectory, ms[0].payload);
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_NE(ok->verdict, Certificate::Verdict::undecided);
}

TEST(Certify, BoundsHoldEverySampleOfTheirSubInterval) {
  const Robot& r = test::paper_robot();
  const auto ms = moves(r, 12, 3);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u01(0, 1);
  int checked = 0;
  double worst_ratio = 0;
  for (const Move& mv : ms)
    for (Law law : kLaws) {
      PlanOptions o;
      o.law = law, o.payload = mv.payload, o.T = 4 + 12 * u01(rng), o.find_least_T = false;
      auto p = plan(r, mv.l0, mv.target, o);
      ASSERT_TRUE(p.ok());
      const Trajectory& tr = p->trajectory;
      const double T = tr.duration();
      for (int k = 0; k < 6; ++k) {
        const double w = T * std::pow(10.0, -4 * u01(rng));  // widths from T down to 1e-4 T
        const double t0 = (T - w) * u01(rng), t1 = t0 + w;
        const MoveBounds b = bounds(r, tr, mv.payload, t0, t1);
        double spread_F = 0, lo_F = 1e300, hi_F = -1e300;
        for (int j = 0; j <= 20; ++j) {
          const double t = t0 + (t1 - t0) * j / 20;
          const Margins m = at(r, tr, mv.payload, t);
          ASSERT_TRUE(m.ok);
          for (int i = 0; i < 4; ++i) {
            ASSERT_LE(b.l[i][0], m.l[i]) << law_name(law) << " t " << t;
            ASSERT_GE(b.l[i][1], m.l[i]);
            ASSERT_LE(b.ld[i][0], m.ld[i]) << law_name(law) << " link " << i + 1 << " t " << t;
            ASSERT_GE(b.ld[i][1], m.ld[i]) << law_name(law) << " link " << i + 1 << " t " << t;
            ASSERT_LE(b.F[i][0], m.F[i]) << law_name(law) << " link " << i + 1 << " t " << t;
            ASSERT_GE(b.F[i][1], m.F[i]) << law_name(law) << " link " << i + 1 << " t " << t;
          }
          for (int h = 0; h < kHingeCount; ++h) {
            ASSERT_LE(b.cosine[h][0], m.cosine[h]) << law_name(law) << " hinge " << h;
            ASSERT_GE(b.cosine[h][1], m.cosine[h]) << law_name(law) << " hinge " << h;
          }
          ASSERT_LE(b.u[0], m.u);
          ASSERT_GE(b.u[1], m.u);
          lo_F = std::min(lo_F, m.F[3]), hi_F = std::max(hi_F, m.F[3]);
          ++checked;
        }
        spread_F = hi_F - lo_F;
        // tightness: over the narrowest sub-intervals the bounds come within a few newtons of the
        // samples' own spread
        if (w < 1e-3 * T) worst_ratio = std::max(worst_ratio, (b.F[3][1] - b.F[3][0]) - spread_F);
      }
    }
  EXPECT_GT(checked, 2000);
  EXPECT_LT(worst_ratio, 1.0) << "N of excess width over a sub-interval of 1e-3 T";
}

// The same for the fastest law's tables, whose whole segments within [t0, t1] are bounded as one group
// (over the path parameter, with the group's bounds of ds/dt and d2s/dt2), as the search takes them.
TEST(Certify, BoundsOverTheFastestLawsSegmentsHoldEverySample) {
  const Robot& r = test::paper_robot();
  const auto ms = moves(r, 12, 4);
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u01(0, 1);
  int checked = 0, grouped = 0, tables = 0;
  for (const Move& mv : ms) {
    PlanOptions o;
    o.law = Law::fastest, o.payload = mv.payload;
    auto p = plan(r, mv.l0, mv.target, o);
    ASSERT_TRUE(p.ok());
    const Trajectory& tr = p->trajectory;
    if (tr.law() != Law::fastest) continue;  // no timing holds the load: a link-sine move shows why
    ++tables;
    const double T = tr.duration();
    const auto& knots = tr.timing().t;
    auto check = [&](double t0, double t1) {
      const MoveBounds b = bounds(r, tr, mv.payload, t0, t1);
      grouped += std::count_if(knots.begin(), knots.end(), [&](double t) { return t > t0 && t < t1; }) > 2;
      // the samples: evenly spread, the instants next to the ends, and every knot inside with the
      // instants just either side of it
      std::vector<double> ts;
      for (int j = 0; j <= 40; ++j) ts.push_back(t0 + (t1 - t0) * j / 40);
      ts.push_back(std::min(t1, t0 + 1e-9)), ts.push_back(std::max(t0, t1 - 1e-9));
      for (double t : knots)
        if (t > t0 && t < t1)
          for (double e : {-1e-9, 0.0, 1e-9}) ts.push_back(std::clamp(t + e, t0, t1));
      for (double t : ts) {
        const Margins m = at(r, tr, mv.payload, t);
        ASSERT_TRUE(m.ok);
        for (int i = 0; i < 4; ++i) {
          ASSERT_LE(b.l[i][0], m.l[i]) << "t " << t;
          ASSERT_GE(b.l[i][1], m.l[i]) << "t " << t;
          ASSERT_LE(b.ld[i][0], m.ld[i]) << "link " << i + 1 << " t " << t;
          ASSERT_GE(b.ld[i][1], m.ld[i]) << "link " << i + 1 << " t " << t;
          ASSERT_LE(b.F[i][0], m.F[i]) << "link " << i + 1 << " t " << t;
          ASSERT_GE(b.F[i][1], m.F[i]) << "link " << i + 1 << " t " << t;
        }
        for (int h = 0; h < kHingeCount; ++h) {
          ASSERT_LE(b.cosine[h][0], m.cosine[h]) << "hinge " << h;
          ASSERT_GE(b.cosine[h][1], m.cosine[h]) << "hinge " << h;
        }
        ++checked;
      }
    };
    auto knot = [&](double t) {
      const auto it = std::lower_bound(knots.begin(), knots.end(), t);
      return it == knots.end() ? knots.back() : *it;
    };
    for (int k = 0; k < 8; ++k) {
      const double w = T * std::pow(10.0, -3 * u01(rng));  // from T down to 1e-3 T: many segments or a few
      const double t0 = (T - w) * u01(rng), t1 = t0 + w;
      check(t0, t1);
      check(knot(t0), k == 7 ? T : knot(std::min(t1, T)));  // from knot to knot: whole segments only
    }
    // whole segments ending where the rate still changes (speeding up or slowing down)
    const auto& sdd = tr.timing().sdd;
    for (size_t k = 3, n = 0; k + 2 < knots.size() && n < 4; ++k)
      if (sdd[k] != 0 && sdd[k + 1] != 0) check(knots[k - 3], knots[k + 1]), ++n, k += 40;
  }
  EXPECT_GE(tables, 10);
  EXPECT_GT(checked, 5000);
  EXPECT_GE(grouped, 60);
}

namespace {

// the limits the move breaks anywhere on the dense samples
std::set<Violation::Kind> broken(const Robot& r, const Trajectory& tr, double payload, double coarse) {
  std::set<Violation::Kind> out;
  const double T = tr.duration();
  const int n = std::max(2, static_cast<int>(std::ceil(T / coarse)));
  for (int k = 0; k <= n; ++k) {
    const Margins m = at(r, tr, payload, std::min(T, k * T / n));
    if (!m.ok) out.insert(Violation::Kind::pose);
    for (const auto& x : m.margins)
      if (x.value < 0) out.insert(x.kind);
  }
  return out;
}

double dense_least_T(const Robot& r, const Plan& p, double payload, double lo, double hi) {
  // lo: dense samples break a limit; hi: they keep every one
  for (int k = 0; k < 40 && hi - lo > 1e-7 * hi; ++k) {
    const double m = 0.5 * (lo + hi);
    (dense(r, make(r, p, m), payload).worst >= 0 ? hi : lo) = m;
  }
  return hi;
}

}  // namespace

// The study: seeded random moves, each with the three laws at --T auto. Every plan certified
// feasible keeps every limit on dense samples (1e-5 s around every peak of every margin); the
// certified least T is never below the dense samples' own and within 0.1 % of it.
TEST(Certify, TheStudyOfRandomMovesHasNoFalseFeasible) {
  const Robot& r = test::paper_robot();
  const auto ms = moves(r, 40, 21);
  ASSERT_EQ(ms.size(), 40u);
  int certified = 0, compared = 0, samples = 0, estimated = 0;
  double worst = 1e300, worst_gap = 0;
  for (size_t k = 0; k < ms.size(); ++k)
    for (Law law : kLaws) {
      PlanOptions o;
      o.law = law, o.payload = ms[k].payload;
      auto p = plan(r, ms[k].l0, ms[k].target, o);
      ASSERT_TRUE(p.ok()) << p.error().message;
      if (!p->certificate.feasible()) {
        EXPECT_FALSE(p->analysis.feasible);
        continue;
      }
      ++certified;
      estimated += p->least_T_note.find("an instant breaks") != std::string::npos;
      const Dense d = dense(r, p->trajectory, ms[k].payload);
      samples += d.samples;
      worst = std::min(worst, d.worst);
      EXPECT_GE(d.worst, -CertifyOptions{}.tolerance)
          << "move " << k << " " << law_name(law) << " T " << p->T << ": " << kind_name(d.kind) << " of link " << d.link
          << " broken by " << -d.worst << " at t = " << d.t;
      // every fourth: the certified least T against a bisection on the dense samples
      if (k % 4 == 0) {
        const double T = *p->least_T;
        const double Td = dense_least_T(r, *p, ms[k].payload, 0.9 * T, T);
        EXPECT_GE(T, Td * (1 - 1e-7)) << "move " << k << " " << law_name(law);
        EXPECT_LE(T, Td * 1.001) << "move " << k << " " << law_name(law);
        worst_gap = std::max(worst_gap, T / Td - 1);
        ++compared;
      }
    }
  std::printf("[ study    ] %d of 120 plans certified feasible (%d least T from the instants' estimate), %d dense samples, "
              "least margin %.3g; least T within %.2g of the dense bisection's (%d compared)\n", certified, estimated, samples,
              worst, worst_gap, compared);
  EXPECT_GE(certified, 100);
  EXPECT_GE(compared, 25);
}

// A move built so that its only violation lies strictly between the samples of the old check
// (dt = 0.01 s): just under the dense samples' least T, the rod-speed peak breaks its limit by a hair
// where no sample falls. The certificate finds it, with a witness inside that gap.
TEST(Certify, AViolationBetweenTheSamplesIsFoundWithItsWitness) {
  const Robot& r = test::paper_robot();
  const auto ms = moves(r, 40, 21);
  int found = 0;
  for (size_t k = 0; k < ms.size() && found < 3; ++k)
    for (Law law : kLaws) {
      PlanOptions o;
      o.law = law, o.payload = ms[k].payload;
      auto p = plan(r, ms[k].l0, ms[k].target, o);
      if (!p || !p->certificate.feasible()) continue;
      const double T = *p->least_T;
      const double Td = dense_least_T(r, *p, ms[k].payload, 0.9 * T, T);
      for (double eps : {1e-6, 1e-7, 1e-8}) {
        const Trajectory tr = make(r, *p, Td * (1 - eps));
        const Dense d = dense(r, tr, ms[k].payload);
        if (d.worst >= 0 || !feasible(r, tr, ms[k].payload, 0.01)) continue;
        // the old check passes, the move breaks a limit: the certificate says so
        const Certificate c = *certify(r, tr, ms[k].payload);
        ASSERT_EQ(c.verdict, Certificate::Verdict::infeasible) << describe(c);
        EXPECT_EQ(c.kind, d.kind);
        // the witness lies strictly between two of the old samples, and the move breaks the limit there
        const double gap = std::fmod(c.t, 0.01);
        EXPECT_GT(gap, 1e-9);
        EXPECT_LT(gap, 0.01 - 1e-9);
        const Margins m = at(r, tr, ms[k].payload, c.t);
        double least = 1e300;
        for (const auto& x : m.margins)
          if (x.kind == c.kind && x.link == c.link) least = std::min(least, x.value);
        EXPECT_LT(least, 0) << "at the witness t = " << c.t;
        EXPECT_GT(c.amount, 0);
        EXPECT_LE(c.amount, -least * (1 + 1e-6) + 1e-15);
        ++found;
        break;
      }
      if (found >= 3) break;
    }
  EXPECT_EQ(found, 3);
}

// Each limit on its own: for every kind, a move that dense samples show breaking that limit and no
// other is certified infeasible for that limit (so no rule of the check can go without a test failing).
namespace {
// Robots that bring every limit near: the paper's, without hinge limits, with narrower hinge cones, with
// a near-singular threshold, and on the mirror assembly (hinges off), in that order.
std::vector<Robot> limit_robots(const Robot& paper) {
  RobotSpec near_singular = paper.spec;
  near_singular.singularity_threshold = 0.35;
  RobotSpec mirror = paper.spec;
  mirror.assembly = Branch::mirror;
  mirror.hinge_limits = false;
  RobotSpec tight = paper.spec;  // narrower hinge cones
  for (auto& h : tight.hinge) h.half_angle *= 0.75;
  return {paper, test::without_hinges(paper), *make_robot(tight), *make_robot(near_singular), *make_robot(mirror)};
}
}  // namespace

TEST(Certify, EveryLimitIsCheckedOnItsOwn) {
  using K = Violation::Kind;
  const Robot& paper = test::paper_robot();
  const std::vector<Robot> robots = limit_robots(paper);
  const auto poses = test::sample_poses(paper, 40, 8);
  std::map<K, int> found;
  auto done = [&] {
    for (K kind : {K::too_short, K::too_long, K::hinge, K::speed, K::force, K::pose, K::assembly})
      if (found[kind] < 2) return false;
    return true;
  };
  for (const Robot& r : robots)
    for (size_t k = 0; k + 1 < poses.size() && !done(); ++k)
      for (double reach : {1.0, 1.8})
        for (Law law : kLaws)
        for (double T : {1.5, 6.0, 40.0})
          for (double payload : {0.0, 60.0}) {
            // to another pose of the service area, or past it
            const Pose& a = poses[k];
            const Pose& e = poses[(k * 7 + 3) % poses.size()];
            const Pose b{a.p_OM + reach * (e.p_OM - a.p_OM), a.phi + reach * (e.phi - a.phi)};
            const Trajectory tr = law == Law::link_sine
                                      ? Trajectory::link_space(r, inverse_kinematics(r, a), inverse_kinematics(r, b), T)
                                      : Trajectory::line(r, law, a, b, T);
            const auto kinds = broken(r, tr, payload, 0.02);
            if (kinds.size() != 1 || found[*kinds.begin()] >= 2) continue;
            const K kind = *kinds.begin();
            const Certificate c = *certify(r, tr, payload);
            ASSERT_EQ(c.verdict, Certificate::Verdict::infeasible) << kind_name(kind) << ": " << describe(c);
            EXPECT_EQ(c.kind, kind) << describe(c);
            EXPECT_TRUE(witnessed(r, tr, payload, c)) << "the witness " << describe(c);
            ++found[kind];
          }
  for (K kind : {K::too_short, K::too_long, K::hinge, K::speed, K::force, K::pose, K::assembly})
    EXPECT_GE(found[kind], 1) << "no move breaks only " << kind_name(kind);
}

// The fastest law rides its limits (TOPP keeps them at the table's knots, 0.5 % inside). Its table's
// segments are certified in groups (over the path parameter, with the group's bounds of ds/dt and
// d2s/dt2), split down to single segments and below where a bound is open. Against dense samples:
// timings inside the limits, on them (margin 1) and past them (margin 1.02) on random moves. No
// certified table breaks a limit; a table the dense samples show broken is never certified, and its
// witness is confirmed by the per-sample code; the groups leave far fewer sub-intervals than segments.
TEST(Certify, TheFastestLawsTableIsCertifiedSegmentsAndAll) {
  const Robot& r = test::paper_robot();
  const auto ms = moves(r, 10, 33);
  int feasible = 0, infeasible = 0, dense_broken = 0;
  double most_intervals = 0;
  for (const Move& mv : ms) {
    PlanOptions o;
    o.law = Law::fastest, o.payload = mv.payload;
    auto p = plan(r, mv.l0, mv.target, o);
    ASSERT_TRUE(p.ok()) << p.error().message;
    for (double margin : {0.995, 1.0, 1.02}) {
      auto tp = fastest_timing(r, p->l0, p->lk, mv.payload, 800, margin);
      if (!tp) continue;
      const Trajectory tr = Trajectory::link_space_timed(r, p->l0, p->lk, tp->timing);
      const Certificate c = *certify(r, tr, mv.payload);
      const Dense d = dense(r, tr, mv.payload);
      const double segments = static_cast<double>(tp->timing.t.size() - 1);
      if (d.worst < 0) ++dense_broken;
      if (c.feasible()) {
        ++feasible;
        const double tol = CertifyOptions{}.tolerance * (d.kind == Violation::Kind::force ? r.spec.force_max : 1.0);
        EXPECT_GE(d.worst, -tol)
            << "margin " << margin << ": " << kind_name(d.kind) << " of link " << d.link << " broken by " << -d.worst
            << " at t = " << d.t;
        if (margin < 1) most_intervals = std::max(most_intervals, c.intervals / segments);
      } else if (c.verdict == Certificate::Verdict::infeasible) {
        ++infeasible;
        EXPECT_TRUE(witnessed(r, tr, mv.payload, c)) << "the witness " << describe(c);
      }
      if (d.worst < -1e-9 * (d.kind == Violation::Kind::force ? r.spec.force_max : 1.0)) {
        EXPECT_FALSE(c.feasible()) << "margin " << margin;
      }
    }
  }
  // the end instant is the table's own (TabulatedTiming::at: at rest, s = s_N, sd_N): a table whose end
  // runs on where its last segment stops is refused at t = T, though no segment's formula breaks a limit
  {
    const Move& mv = ms[0];
    PlanOptions o;
    o.law = Law::fastest, o.payload = mv.payload;
    auto p = plan(r, mv.l0, mv.target, o);
    ASSERT_TRUE(p.ok() && p->trajectory.law() == Law::fastest);
    TabulatedTiming tb = p->trajectory.timing();
    ASSERT_TRUE(certify(r, p->trajectory, mv.payload)->feasible());
    tb.sd.back() = 10;
    const Trajectory tr = Trajectory::link_space_timed(r, p->l0, p->lk, tb);
    const Certificate c = *certify(r, tr, mv.payload);
    ASSERT_EQ(c.verdict, Certificate::Verdict::infeasible) << describe(c);
    EXPECT_EQ(c.kind, Violation::Kind::speed);
    EXPECT_EQ(c.t, tr.duration());
    EXPECT_GT(std::abs(tr.at(tr.duration()).ld[c.link - 1]), r.spec.speed_unloaded);
  }
  std::printf("[ fastest  ] %d tables certified feasible, %d infeasible, %d broken on dense samples; at most %.3g "
              "sub-intervals per segment\n", feasible, infeasible, dense_broken, most_intervals);
  EXPECT_GE(feasible, 10);
  EXPECT_GE(infeasible, 5);
  EXPECT_LT(most_intervals, 0.5);
}

// The least-T search's two ways against each other: from the instants' estimate (certified just above
// it, an instant broken for certain 1e-6 below) and by doubling and bisection alone (every trial
// certified). On the study's moves both answers are certified and lie within 1e-6 of each other.
TEST(Certify, TheLeastTFromTheEstimateAgreesWithTheBisection) {
  const Robot& r = test::paper_robot();
  const auto ms = moves(r, 40, 21);
  int compared = 0;
  double worst = 0;
  for (size_t k = 0; k < ms.size(); k += 2)
    for (Law law : kLaws) {
      PlanOptions o;
      o.law = law, o.payload = ms[k].payload, o.T = 10.0, o.find_least_T = false;
      auto p = plan(r, ms[k].l0, ms[k].target, o);
      ASSERT_TRUE(p.ok());
      const LeastDuration le = least_feasible_T(r, *p, ms[k].payload, true);
      const LeastDuration lb = least_feasible_T(r, *p, ms[k].payload, false);
      const auto &te = le.T, &tb = lb.T;
      const std::string &note_e = le.note, &note_b = lb.note;
      const Certificate &ce = le.certificate, &cb = lb.certificate;
      ASSERT_EQ(te.has_value(), tb.has_value()) << note_e << " / " << note_b;
      if (!te) continue;
      EXPECT_TRUE(ce.feasible()) << describe(ce);
      EXPECT_TRUE(cb.feasible()) << describe(cb);
      EXPECT_NE(note_e, note_b);  // each took its own way
      EXPECT_NEAR(*te, *tb, 1e-6 * *tb) << "move " << k << " " << law_name(law);
      // the estimate's instant: broken for certain just below its least T, kept just above (by the
      // one-sample code there too)
      CertifiedPath path(r, p->trajectory, ms[k].payload);
      const CertifiedPath::Estimate e = path.estimate();
      ASSERT_TRUE(std::isfinite(e.T));
      EXPECT_LE(e.T, *tb * (1 + 1e-9));
      EXPECT_TRUE(path.broken(e.T * (1 - 1e-6), e.tau));
      EXPECT_FALSE(path.broken(e.T * (1 + 1e-6), e.tau));
      const Trajectory below = make(r, *p, e.T * (1 - 1e-6));
      double least = 1e300;
      for (const auto& x : at(r, below, ms[k].payload, e.tau * below.duration()).margins) least = std::min(least, x.value);
      EXPECT_LT(least, 0) << "move " << k << " " << law_name(law);
      worst = std::max(worst, std::abs(*te / *tb - 1));
      ++compared;
    }
  std::printf("[ least T  ] from the estimate and by bisection: %d compared, within %.2g\n", compared, worst);
  EXPECT_GE(compared, 50);
}

// The first look (CertifyOptions::natural_first): plain interval arithmetic over a sub-interval before
// its Taylor models. A model's range lies within that extension, so the look may only finish a
// sub-interval the models would have kept too: with it and without it, the same verdicts, the same
// sub-intervals, the same witnesses, on random moves of every law from just past their least T (the
// limits touched) to far from it, and moves past their limits. And it does finish most of the
// sub-intervals far from the limits, which is what it is for. The roots' looks in SIMD lanes
// (CertifyOptions::lanes) keep exactly the sub-intervals the one-at-a-time look keeps: the same counts.
// The deeper look (CertifyOptions::deeper, the default) may split where the models need not: the same
// verdicts again (or feasible where the models end undecided); where it decides, its pieces a partition
// kept by the look; where it does not, the certificate is the plain look's, exactly.
TEST(Certify, TheFirstLookInIntervalsChangesNoVerdict) {
  const Robot& r = test::paper_robot();
  const auto ms = moves(r, 40, 34);
  int compared = 0, feasible = 0, infeasible = 0, far_intervals = 0, far_natural = 0, some_kept = 0, some_open = 0;
  int deeper_decided = 0, deeper_feasible_near = 0;
  CertifyOptions with, without, one_at_a_time, deeper;
  with.deeper = without.deeper = one_at_a_time.deeper = 0;
  without.natural_first = false;
  one_at_a_time.lanes = false;
  for (size_t k = 0; k < ms.size(); k += 2)
    for (Law law : kLaws) {
      PlanOptions o;
      o.law = law, o.payload = ms[k].payload;
      auto p = plan(r, ms[k].l0, ms[k].target, o);
      ASSERT_TRUE(p.ok());
      if (!p->least_T) continue;
      for (double f : {0.97, 1.0 + 1e-6, 1.01, 1.05, 1.5, 4.0}) {
        const Trajectory tr = make(r, *p, *p->least_T * f);
        const Certificate a = *certify(r, tr, ms[k].payload, with), b = *certify(r, tr, ms[k].payload, without);
        const Certificate c = *certify(r, tr, ms[k].payload, one_at_a_time);
        ASSERT_EQ(a.verdict, b.verdict) << "move " << k << " " << law_name(law) << " x" << f << ": " << describe(a) << " / " << describe(b);
        EXPECT_EQ(a.intervals, b.intervals) << "move " << k << " " << law_name(law) << " x" << f;
        EXPECT_EQ(a.kind, b.kind);
        EXPECT_EQ(a.link, b.link);
        EXPECT_EQ(a.t, b.t);
        EXPECT_EQ(a.t_end, b.t_end);
        EXPECT_EQ(a.amount, b.amount);
        EXPECT_EQ(b.natural, 0);
        EXPECT_LE(a.natural, a.intervals);
        // in lanes and one at a time: the same sub-intervals kept by the look
        EXPECT_EQ(a.natural, c.natural) << "move " << k << " " << law_name(law) << " x" << f;
        EXPECT_EQ(a.intervals, c.intervals);
        EXPECT_EQ(a.verdict, c.verdict);
        // deeper
        const Certificate e = *certify(r, tr, ms[k].payload, deeper);
        const bool decided = e.intervals != a.intervals || e.natural != a.natural;
        if (decided) {
          EXPECT_TRUE(e.feasible()) << "move " << k << " " << law_name(law) << " x" << f << ": " << describe(e);
          // a binary tree on the eight roots whose leaves, all kept, are the look's: leaves = splits + 8
          EXPECT_EQ(e.intervals, 2 * e.natural - 8);
          EXPECT_GT(e.intervals, 8);
          EXPECT_TRUE(a.feasible() || a.verdict == Certificate::Verdict::undecided) << describe(a);
          ++deeper_decided, deeper_feasible_near += f < 1.02;
        } else {
          EXPECT_EQ(e.verdict, a.verdict);
          EXPECT_EQ(e.kind, a.kind);
          EXPECT_EQ(e.t, a.t);
          EXPECT_EQ(e.t_end, a.t_end);
          EXPECT_EQ(e.amount, a.amount);
        }
        some_kept += a.natural > 0, some_open += a.natural < 8;
        feasible += a.feasible(), infeasible += a.verdict == Certificate::Verdict::infeasible;
        if (f == 4.0) far_intervals += a.intervals, far_natural += a.natural;
        ++compared;
      }
    }
  std::printf("[ look     ] %d certificates the same with and without it (%d feasible, %d infeasible); at 4x the least T it "
              "kept %d of %d sub-intervals; the deeper look decided %d (%d within 2 %% of the least T)\n", compared, feasible,
              infeasible, far_natural, far_intervals, deeper_decided, deeper_feasible_near);
  EXPECT_GE(deeper_decided, 30);
  EXPECT_GE(compared, 250);
  EXPECT_GE(feasible, 150);
  EXPECT_GE(infeasible, 50);
  // (both answers of the lanes were compared: roots kept, and roots left to the models)
  EXPECT_GE(some_kept, 100);
  EXPECT_GE(some_open, 100);
  EXPECT_GE(far_natural, far_intervals / 2);
}

// The first look at the roots in SIMD lanes (certify.cpp's look_lanes) against the same look one
// sub-interval at a time (natural()): root by root, the same ones kept. Over robots that bring every
// limit near (limit_robots, two more thresholds of singularity, and the working robot on the mirror
// assembly's poses), short moves, moves within the service area and past it, the three laws at short
// and long durations, with and without a payload, at the default tolerance and at wide ones (a wide
// tolerance lets a bound lie past its limit and within the tolerance, where a broken-for-certain rule
// decides), and root counts that fill the eight lanes, leave some spare, and take two passes.
TEST(Certify, TheLookInLanesKeepsTheRootsTheLookOneAtATimeKeeps) {
  const Robot& paper = test::paper_robot();
  const std::vector<Robot> near = limit_robots(paper);
  // thresholds of singularity between the distances the service area's poses keep from the gripper's
  // singularity (0.14 to 0.37) and from the base's (0.24 to 0.65): some sub-intervals near one only
  RobotSpec near_tilt = paper.spec, nearer_tilt = paper.spec;
  near_tilt.singularity_threshold = 0.22, nearer_tilt.singularity_threshold = 0.26;
  const Robot &free = near[1], &mirrored = near[4];
  // the robot and the poses its moves join: the working robot's own, and (for the assembly) the mirror
  // assembly's, whose lengths the working robot also has
  struct Case {
    Robot r;
    std::vector<Pose> poses;
  };
  const auto poses = test::sample_poses(paper, 24, 5);
  const Case cases[] = {{near[0], poses}, {free, poses}, {near[2], poses}, {near[3], poses},
                        {mirrored, poses}, {*make_robot(near_tilt), poses}, {*make_robot(nearer_tilt), poses},
                        {free, test::sample_poses(mirrored, 24, 6)}};
  long roots = 0, kept = 0, compared = 0;
  for (const Case& cs : cases)
    for (size_t k = 0; k + 1 < cs.poses.size(); ++k)
      for (double reach : {0.25, 1.0, 1.8})
        for (Law law : kLaws)
          for (double T : {1.5, 6.0, 40.0})
            for (double payload : {0.0, 60.0}) {
              const Robot& r = cs.r;
              const Pose& a = cs.poses[k];
              const Pose& e = cs.poses[(k * 7 + 3) % cs.poses.size()];
              const Pose b{a.p_OM + reach * (e.p_OM - a.p_OM), a.phi + reach * (e.phi - a.phi)};
              const Trajectory tr = law == Law::link_sine
                                        ? Trajectory::link_space(r, inverse_kinematics(r, a), inverse_kinematics(r, b), T)
                                        : Trajectory::line(r, law, a, b, T);
              for (double tol : {1e-12, 1e-3, 0.03, 0.3, 1.0})
                for (int initial : {8, 5, 13}) {
                  CertifyOptions o;
                  o.tolerance = tol, o.initial = initial;
                  const std::uint64_t lanes = detail::first_look_at_roots(r, tr, payload, o, true);
                  const std::uint64_t one = detail::first_look_at_roots(r, tr, payload, o, false);
                  ASSERT_EQ(lanes, one) << law_name(law) << " move " << k << " x" << reach << " T " << T << " payload "
                                        << payload << " tolerance " << tol << ", " << initial << " roots";
                  roots += initial, kept += std::popcount(one), ++compared;
                }
            }
  // and where only the base's distance to singularity is short: short moves from the poses that lie
  // nearer the base's singularity than the gripper's, on a robot whose threshold lies between the two
  // and whose links are stronger
  int near_base = 0;
  const auto many = test::sample_poses(paper, 1500, 5);
  for (size_t k = 0; k + 1 < many.size() && near_base < 8; ++k) {
    const Singularity sg = singularity(paper, many[k]);
    if (!(sg.gripper > sg.base + 0.005)) continue;
    RobotSpec between = paper.spec;
    between.singularity_threshold = 0.5 * (sg.gripper + sg.base);
    between.force_max *= 4;  // (near the base's singularity link 4 holds the base at a long lever)
    const Robot r = *make_robot(between);
    const Pose& a = many[k];
    const Pose b{a.p_OM + 0.02 * (many[k + 1].p_OM - a.p_OM), a.phi + 0.02 * (many[k + 1].phi - a.phi)};
    for (Law law : kLaws) {
      const Trajectory tr = law == Law::link_sine
                                ? Trajectory::link_space(r, inverse_kinematics(r, a), inverse_kinematics(r, b), 40)
                                : Trajectory::line(r, law, a, b, 40);
      const std::uint64_t lanes = detail::first_look_at_roots(r, tr, 0, {}, true);
      const std::uint64_t one = detail::first_look_at_roots(r, tr, 0, {}, false);
      ASSERT_EQ(lanes, one) << law_name(law) << " near the base's singularity, pose " << k;
      roots += 8, kept += std::popcount(one), ++compared;
    }
    ++near_base;
  }
  EXPECT_GE(near_base, 3);
#if defined(__x86_64__)
  const char* how = __builtin_cpu_supports("x86-64-v4") ? "in AVX-512 lanes" : "no AVX-512 here: both one at a time";
#else
  const char* how = "in lanes";
#endif
  std::printf("[ lanes    ] %ld looks compared (%s): %ld of %ld roots kept by both, the rest by neither\n", compared, how, kept,
              roots);
  // (both answers, many times: most of these moves are fast or leave the service area)
  EXPECT_GE(kept, roots / 20);
  EXPECT_LE(kept, roots - roots / 20);
}

namespace {

// Re-targets: a move planned, then at a random instant of it a blend from its state there to another
// seeded target's end lengths, over a random duration
std::vector<std::pair<Trajectory, double>> blends(const Robot& r, int count, unsigned seed) {
  const auto ms = moves(r, 2 * count, seed);
  std::mt19937_64 rng(seed + 1);
  std::uniform_real_distribution<double> u01(0, 1);
  std::vector<std::pair<Trajectory, double>> out;
  for (size_t k = 0; k + 1 < ms.size() && int(out.size()) < count; k += 2) {
    PlanOptions o;
    o.payload = ms[k].payload, o.T = 3 + 5 * u01(rng), o.find_least_T = false, o.figures = false;
    auto p = plan(r, ms[k].l0, ms[k].target, o);
    if (!p.ok()) continue;
    const MotionState s = p->trajectory.at(p->T * (0.15 + 0.7 * u01(rng)));
    PlanOptions o2 = o;
    auto p2 = plan(r, s.l, ms[k + 1].target, o2);
    if (!p2.ok() || !p2->target_reachable) continue;
    const Vec4 ld(s.ld[0], s.ld[1], s.ld[2], s.ld[3]), ldd(s.ldd[0], s.ldd[1], s.ldd[2], s.ldd[3]);
    out.emplace_back(Trajectory::blend(r, s.l, ld, ldd, p2->lk, 1.5 + 8 * u01(rng)), ms[k].payload);
  }
  return out;
}

}  // namespace

// The bounds of a blend (each link its own quintic: the path's rates per unit s vary along it) hold
// every sample of the per-sample code over random sub-intervals, as the laws' do.
TEST(Certify, ABlendsBoundsHoldEverySample) {
  const Robot& r = test::paper_robot();
  const auto bs = blends(r, 20, 11);
  ASSERT_GE(bs.size(), 15u);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u01(0, 1);
  int checked = 0, nans = 0;
  for (const auto& [tr, payload] : bs) {
    const double T = tr.duration();
    for (int k = 0; k < 6; ++k) {
      const double w = T * std::pow(10.0, -4 * u01(rng));
      const double t0 = (T - w) * u01(rng), t1 = t0 + w;
      const MoveBounds b = bounds(r, tr, payload, t0, t1);
      // (a NaN bound says nothing, and the search splits such a sub-interval: a wide one may reach
      // where a rounding of the square root's argument is below zero)
      bool nan = false;
      for (int i = 0; i < 4; ++i) nan |= std::isnan(b.F[i][0] + b.F[i][1] + b.l[i][0] + b.ld[i][0] + b.ld[i][1]);
      if (nan) {
        ++nans;
        EXPECT_GT(w, 1e-2 * T) << "a narrow sub-interval without bounds";
        continue;
      }
      for (int j = 0; j <= 20; ++j) {
        const double t = t0 + (t1 - t0) * j / 20;
        const Margins m = at(r, tr, payload, t);
        if (!m.ok) continue;
        for (int i = 0; i < 4; ++i) {
          ASSERT_LE(b.l[i][0], m.l[i]) << "t " << t;
          ASSERT_GE(b.l[i][1], m.l[i]) << "t " << t;
          ASSERT_LE(b.ld[i][0], m.ld[i]) << "link " << i + 1 << " t " << t;
          ASSERT_GE(b.ld[i][1], m.ld[i]) << "link " << i + 1 << " t " << t;
          ASSERT_LE(b.F[i][0], m.F[i]) << "link " << i + 1 << " t " << t;
          ASSERT_GE(b.F[i][1], m.F[i]) << "link " << i + 1 << " t " << t;
        }
        for (int h = 0; h < kHingeCount; ++h) {
          ASSERT_LE(b.cosine[h][0], m.cosine[h]) << "hinge " << h;
          ASSERT_GE(b.cosine[h][1], m.cosine[h]) << "hinge " << h;
        }
        ++checked;
      }
      // and not loose: over the narrowest, within a few newtons of the samples' own spread
      if (w < 1e-3 * T) {
        double lo = 1e300, hi = -1e300;
        for (int j = 0; j <= 20; ++j) {
          const Margins m = at(r, tr, payload, t0 + (t1 - t0) * j / 20);
          if (m.ok) lo = std::min(lo, m.F[0]), hi = std::max(hi, m.F[0]);
        }
        if (hi >= lo) {
          EXPECT_LT((b.F[0][1] - b.F[0][0]) - (hi - lo), 1.0);
        }
      }
    }
  }
  std::printf("[ blends   ] %d samples within their sub-interval's bounds; %d of %zu sub-intervals without bounds\n", checked, nans, 6 * bs.size());
  EXPECT_GT(checked, 1500);
  EXPECT_LT(nans, 12);
}

// A blend certified feasible breaks no limit at any dense sample; one certified infeasible has its
// witness confirmed by the per-sample code; both verdicts occur.
TEST(Certify, BlendsHaveNoFalseFeasibleAndTheirWitnessesHold) {
  const Robot& r = test::paper_robot();
  const auto bs = blends(r, 30, 23);
  ASSERT_GE(bs.size(), 20u);
  int feasible = 0, infeasible = 0;
  for (const auto& [tr, payload] : bs) {
    const Certificate c = *certify(r, tr, payload);
    if (c.feasible()) {
      ++feasible;
      const Dense d = dense(r, tr, payload, 2e-3);
      EXPECT_GE(d.worst, -CertifyOptions{}.tolerance) << kind_name(d.kind) << " of link " << d.link << " at t = " << d.t << " of " << tr.duration();
    } else if (c.verdict == Certificate::Verdict::infeasible) {
      ++infeasible;
      EXPECT_TRUE(witnessed(r, tr, payload, c)) << describe(c);
    }
    // the same blend much faster breaks something (the rods' speed): infeasible, with a witness
    const MotionState s0 = tr.at(0);
    const Trajectory fast = Trajectory::blend(r, tr.l0(), Vec4(s0.ld[0], s0.ld[1], s0.ld[2], s0.ld[3]),
                                              Vec4(s0.ldd[0], s0.ldd[1], s0.ldd[2], s0.ldd[3]), tr.lk(), 0.2);
    const Certificate cf = *certify(r, fast, payload);
    if (cf.verdict == Certificate::Verdict::infeasible) {
      ++infeasible;
      EXPECT_TRUE(witnessed(r, fast, payload, cf)) << describe(cf);
    }
    EXPECT_FALSE(cf.feasible());
  }
  std::printf("[ blends   ] %d certified feasible, %d infeasible with their witnesses\n", feasible, infeasible);
  EXPECT_GE(feasible, 5);
  EXPECT_GE(infeasible, 20);
}
