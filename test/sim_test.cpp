// Closed-loop simulation: tracking, determinism, float against double, contour control, faults.
#include "sim/closed_loop.hpp"

#include <gtest/gtest.h>
#include <cstdio>

#include "dcu/core.hpp"
#include "host/program.hpp"
#include "test_util.hpp"
#include "tripod/planner.hpp"

using namespace tripod;
using tripod::test::paper_robot;

namespace {

const Lengths kL0{1.400, 1.500, 1.352, 0.903};

const Plan& nominal_plan() {
  static const Plan p = [] {
    PlanOptions o;
    o.law = Law::link_sine, o.payload = 15, o.find_least_T = false;
    return *plan(paper_robot(), kL0, Vec3(0.1, 1.4, 0.2), o);  // T: the least feasible
  }();
  return p;
}

sim::SimResult run(sim::SimOptions o, const Plan& p = nominal_plan()) {
  o.payload = 15;
  auto r = sim::simulate_closed_loop(paper_robot(), p.trajectory, o);
  EXPECT_TRUE(r.ok());
  EXPECT_TRUE(r->refused.empty()) << r->refused;
  return *r;
}

}  // namespace

TEST(ClosedLoop, TracksThePlan) {
  const sim::SimResult r = run({});
  EXPECT_LT(r.contour_max, 2e-3);
  EXPECT_LT(r.final_error, 0.5e-3);
  EXPECT_GE(r.t_done, 0);
  EXPECT_EQ(r.commands_outside_limits, 0);
  for (int i = 0; i < 4; ++i) EXPECT_LT(r.link_error_max[i], 2e-3);
  // Fig. 9: the measured lengths follow the program
  ASSERT_GT(r.records.size(), 100u);
}

TEST(ClosedLoop, TheSameSeedGivesTheSameResult) {
  sim::SimOptions o;
  o.seed = 7;
  const sim::SimResult a = run(o), b = run(o);
  ASSERT_EQ(a.records.size(), b.records.size());
  for (size_t k = 0; k < a.records.size(); ++k)
    for (int i = 0; i < 4; ++i) ASSERT_EQ(a.records[k].measured[i], b.records[k].measured[i]);
  o.seed = 8;
  const sim::SimResult c = run(o);
  bool differs = false;
  for (size_t k = 0; k < a.records.size() && k < c.records.size(); ++k) differs |= a.records[k].measured[0] != c.records[k].measured[0];
  EXPECT_TRUE(differs);
}

TEST(ClosedLoop, SinglePrecisionCostsNoAccuracyThatMatters) {
  // the target's float against a double reference on the same noise: within a tenth of an ADC count's
  // worth of error (one count is 0.15 mm of rod)
  sim::SimOptions f, d;
  d.single_precision = false;
  const sim::SimResult a = run(f), b = run(d);
  EXPECT_NEAR(a.final_error, b.final_error, 0.05e-3);
  EXPECT_NEAR(a.contour_max, b.contour_max, 0.05e-3);
  EXPECT_NEAR(a.contour_rms, b.contour_rms, 0.02e-3);
}

TEST(ClosedLoop, ContourControlKeepsALaggingLinkOnThePath) {
  // link 3 slowed by an extra 2000 N against its motion
  sim::SimOptions c, ind;
  c.extra_load[2] = ind.extra_load[2] = 2000;
  ind.contour = false;
  const sim::SimResult a = run(c), b = run(ind);
  EXPECT_LT(a.contour_max, 0.5 * b.contour_max);
  EXPECT_LT(a.contour_rms, 0.6 * b.contour_rms);
  EXPECT_LT(a.final_error, 1e-3);
  EXPECT_EQ(a.commands_outside_limits, 0);
  EXPECT_EQ(b.commands_outside_limits, 0);
}

TEST(ClosedLoop, EveryFaultEndsInTheSafeState) {
  struct Case {
    sim::Fault f;
    double within;  // the stated time to the safe state [s]
  };
  const Case cases[] = {
      {{sim::Fault::Kind::sensor_open, 2, 2.0}, 0.0011},    // the next step
      {{sim::Fault::Kind::sensor_short, 4, 2.0}, 0.0011},
      {{sim::Fault::Kind::lost_commands, 1, 2.0}, 0.1011},  // the watchdog: 100 steps
      {{sim::Fault::Kind::stall, 1, 1.0}, 1.5},             // the lag builds, then the clock is held 0.5 s
      {{sim::Fault::Kind::overload, 3, 1.0, 3000}, 1.5},    // the clutch slips: a stall
  };
  for (const Case& c : cases) {
    sim::SimOptions o;
    o.faults = {c.f};
    const sim::SimResult r = run(o);
    ASSERT_EQ(r.faults.size(), 1u);
    const auto& rep = r.faults[0];
    ASSERT_GE(rep.t_safe, 0) << sim::fault_name(c.f.kind);
    EXPECT_LE(rep.t_safe - c.f.t, c.within) << sim::fault_name(c.f.kind);
    EXPECT_TRUE(rep.status & dcu::kFaultLatched);
    EXPECT_GE(rep.t_stopped, rep.t_safe);
    EXPECT_LE(rep.t_stopped - rep.t_safe, 0.2) << sim::fault_name(c.f.kind);
    EXPECT_EQ(r.commands_outside_limits, 0) << sim::fault_name(c.f.kind);
    EXPECT_TRUE(r.final_status & dcu::kFaultLatched);  // latched to the end
  }
}

namespace {

// the demo's feasible straight line (line-cubic, 15 kg, ending where the links hold it within 95 % of
// their force limit), planned as the host plans it: 2.5 mm inside the ranges
const Plan& demo_line_plan() {
  static const Plan p = [] {
    static const Robot rx = *host::executable_robot(paper_robot());
    PlanOptions o;
    o.law = Law::line_cubic, o.payload = 15, o.hold_forces = true, o.hold_fraction = 0.95, o.find_least_T = false;
    return *plan(rx, kL0, Vec3(0.126173, 1.38848, -0.275041), o);
  }();
  return p;
}

}  // namespace

// A jammed or overloaded rod, on either move, on each link, at times along the move: wherever the rod
// cannot move while it is driven at a duty of at least 0.3, the safe state follows within 100 ms.
TEST(ClosedLoop, AJammedOrOverloadedRodIsCaughtWithin100msOfBeingDrivenAt0_3) {
  int caught = 0;
  double worst = 0;
  for (const Plan* p : {&nominal_plan(), &demo_line_plan()}) {
    for (int link = 1; link <= 4; ++link) {
      for (double t : {0.5, 1.5, 2.5, 3.5, 4.5}) {
        for (auto kind : {sim::Fault::Kind::stall, sim::Fault::Kind::overload}) {
          sim::SimOptions o;
          o.faults = {sim::Fault{kind, link, t, 3000}};
          const sim::SimResult r = run(o, *p);
          const auto& rep = r.faults[0];
          EXPECT_EQ(r.commands_outside_limits, 0);
          if (rep.t_safe < 0) {
            // not caught: then the rod could carry the overload, or was at its end when it jammed, and the
            // move ended (done: every rod within its tolerance of the end)
            EXPECT_GE(r.t_done, 0) << sim::fault_name(kind) << " link " << link << " at " << t;
            continue;
          }
          if (rep.t_driven < 0) continue;  // caught by the clock's hold while the duty was below 0.3
          ++caught;
          worst = std::max(worst, rep.t_safe - rep.t_driven);
          EXPECT_LE(rep.t_safe - rep.t_driven, 0.100) << sim::fault_name(kind) << " link " << link << " at " << t;
          // the stall check, or the bridge's own overcurrent shutdown first (a locked rotor above duty 0.88)
          EXPECT_TRUE(rep.status & (dcu::kFaultStall | dcu::kFaultDriver)) << sim::fault_name(kind) << " link " << link << " at " << t << " status " << std::hex << rep.status;
          EXPECT_TRUE(rep.status & (1u << (dcu::kFaultLinkShift + link - 1)))
              << "the stuck link named: " << sim::fault_name(kind) << " link " << link << " at " << t << " status " << std::hex << rep.status;
        }
      }
    }
  }
  EXPECT_GE(caught, 50);  // most of the 80 cases are caught by the duty's check
  std::printf("caught %d of 80 by the duty's check; at most %.3f s after the stuck rod's duty reached 0.3\n", caught, worst);
}

// ... and never on a rod that moves as it should: the nominal moves over many noise seeds, with the
// payload, end in done with no fault.
TEST(ClosedLoop, NoStallIsReportedOnMovesThatRunAsPlanned) {
  for (const Plan* p : {&nominal_plan(), &demo_line_plan()}) {
    for (unsigned seed = 1; seed <= 12; ++seed) {
      sim::SimOptions o;
      o.seed = seed;
      const sim::SimResult r = run(o, *p);
      EXPECT_GE(r.t_done, 0) << "seed " << seed;
      EXPECT_FALSE(r.final_status & dcu::kFaultBits) << "seed " << seed << " status " << r.final_status;
    }
    // the rods 2.5 mm off the program's first knot, each way (START allows 3 mm): the first duty is a
    // step of 0.31, and the rods take their motor's lag and the estimate's to follow it
    for (double off : {-0.0025, 0.0025}) {
      sim::SimOptions o;
      Lengths s = p->trajectory.l0();
      for (int i = 0; i < 4; ++i) s[i] += (i % 2 ? -off : off);
      o.start = s;
      const sim::SimResult r = run(o, *p);
      EXPECT_GE(r.t_done, 0) << "off " << off;
      EXPECT_FALSE(r.final_status & dcu::kFaultBits) << "off " << off << " status " << r.final_status;
    }
  }
}

// The fault names the command line, the Python module and dcu-sim take, parsed in one place
// (sim::parse_fault): every form, and what is refused (a blank anywhere, a link where none belongs or
// none where one does, a link past 4, a time past its range)
TEST(Faults, ParsedInOnePlace) {
  const auto stall = sim::parse_fault("stall:2@1.5");
  ASSERT_TRUE(stall);
  EXPECT_EQ(stall->kind, sim::Fault::Kind::stall);
  EXPECT_EQ(stall->link, 2);
  EXPECT_DOUBLE_EQ(stall->t, 1.5);
  const auto lost = sim::parse_fault("lost-commands@4");
  ASSERT_TRUE(lost);
  EXPECT_EQ(lost->kind, sim::Fault::Kind::lost_commands);
  EXPECT_TRUE(sim::parse_fault("sensor-open:1@0"));
  EXPECT_TRUE(sim::parse_fault("epos-line@2"));
  for (const char* bad : {"stall:1@ 1", " stall:1@1", "stall:1@1 ", "stall :1@1", "stall:1@1\t", "stall:5@1", "stall:0@1",
                          "stall@1", "lost-commands:1@1", "stall:1@-1", "stall:1@1e7", "stall:1@nan", "stall:1@", "stall:1",
                          "smoke:1@1", ""}) {
    const auto f = sim::parse_fault(bad);
    EXPECT_FALSE(f) << "'" << bad << "'";
    if (!f) EXPECT_EQ(f.error().code, Error::Code::invalid_argument);
  }
  // and the laws, the same way
  ASSERT_TRUE(parse_law("line-cubic"));
  EXPECT_EQ(*parse_law("line-cubic"), Law::line_cubic);
  EXPECT_EQ(*parse_law("fastest"), Law::fastest);
  EXPECT_FALSE(parse_law("blend"));  // a re-target's law, not one a user asks for
  EXPECT_FALSE(parse_law("Line-cubic"));
  EXPECT_FALSE(parse_law(""));
}

// sim::outside_limits lets only the rod of an end search past its soft limit, the rod Outputs::seek_link
// names as a link 1..4 (0: none): link 2 seeking is rod index 1, and no other rod
TEST(Rig, OutsideLimitsExemptsTheRodSeekLinkNamesOneToFour) {
  dcu::Config<double> c;
  for (int i = 0; i < 4; ++i) c.l_min[i] = 1.0, c.l_max[i] = 1.5;
  c.soft_margin = 0.002;
  for (int rod = 0; rod < 4; ++rod) {
    dcu::Outputs<double> out{};
    for (int i = 0; i < 4; ++i) out.length[i] = 1.25;
    // the rod retracting at a seek's duty, 1 mm inside its soft margin
    out.length[rod] = 1.001, out.in_b[rod] = true, out.duty[rod] = 0.1;
    for (int link = 0; link <= 4; ++link) {
      out.seek_link = link;
      EXPECT_EQ(sim::outside_limits(c, out), link == rod + 1 ? 0 : 1) << "rod index " << rod << ", seek_link " << link;
    }
  }
}
