// The masses of eq. 3 from telemetry (tripod/masses.hpp, tripod identify --masses): the force regressor
// against inverse dynamics, the designed move's masses against the simulation's own in 100 seeded runs
// with the sensor noise, what an ordinary move does not tell, and the command line on a telemetry CSV
// and a station's log.
#include "tripod/masses.hpp"

#include <gtest/gtest.h>

#include "tripod/io/csv.hpp"
#include "tripod/io/robot_file.hpp"
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "host/station_log.hpp"
#include "host/telemetry.hpp"
#include "sim/closed_loop.hpp"
#include "test_util.hpp"
#include "tripod/certify.hpp"
#include "tripod/dynamics.hpp"
#include "tripod/planner.hpp"

using namespace tripod;
using nlohmann::json;
using tripod::test::paper_robot;

namespace {

// the test's box of masses, the issue's: payloads 10-50 kg, m_A 40-80 kg
constexpr double kPayloadMin = 10, kPayloadMax = 50, kMassAMin = 40, kMassAMax = 80;

const MassDesign& box_design() {
  static const MassDesign d = [] {
    MassDesignOptions o;
    o.payload_min = kPayloadMin, o.payload_max = kPayloadMax, o.m_A_min = kMassAMin, o.m_A_max = kMassAMax;
    auto r = design_mass_move(paper_robot(), o);
    EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
    return *r;
  }();
  return d;
}

// the machine as simulated: the paper's robot with this m_A (its m, 50 kg, the robot file's)
Robot machine(double m_A) {
  RobotSpec s = paper_spec();
  s.m_A = m_A;
  return *make_robot(s);
}

// Legs a -> b -> a ... of link-sine moves (T_ab, T_ba), each simulated closed loop (DCU, drives, sensors
// with their seeded noise) from where the last one left the rods; the DCU's telemetry of them all on
// one clock, each leg's ticks a gap after the last's, as a station's log holds them.
struct Leg {
  size_t first = 0, last = 0;  // rows
  uint64_t start_tick = 0;
};
struct Telemetry {
  std::vector<host::TelemetryRow> rows;
  std::vector<Leg> legs;
};
Telemetry simulate_legs(const Robot& truth, const Lengths& a, const Lengths& b, double T_ab, double T_ba, int legs, double payload,
                        unsigned seed) {
  const Trajectory out = Trajectory::link_space(truth, a, b, T_ab), back = Trajectory::link_space(truth, b, a, T_ba);
  Telemetry tel;
  Lengths at = a;
  uint64_t tick0 = 1000;
  uint32_t seq0 = 0;
  for (int k = 0; k < legs; ++k) {
    sim::SimOptions so;
    so.payload = payload, so.seed = seed * 1000 + unsigned(k), so.extra_time = 0.3, so.start = at;
    auto res = sim::simulate_closed_loop(truth, k % 2 ? back : out, so);
    EXPECT_TRUE(res.ok());
    EXPECT_TRUE(res->refused.empty()) << res->refused;
    EXPECT_EQ(res->commands_outside_limits, 0);
    Leg leg;
    leg.first = tel.rows.size(), leg.start_tick = tick0;
    for (host::TelemetryRow row : res->telemetry) {
      row.tick += tick0, row.seq += seq0;
      tel.rows.push_back(row);
    }
    leg.last = tel.rows.size() - 1;
    tel.legs.push_back(leg);
    tick0 = tel.rows.back().tick + 50, seq0 = tel.rows.back().seq;
    at = res->records.back().measured;  // the rods' true lengths where the leg left them
  }
  return tel;
}

std::vector<DriveSample> samples_of(const Telemetry& tel, double rate = 1000) {
  std::vector<DriveSample> s;
  for (const auto& row : tel.rows) {
    DriveSample x;
    x.t = double(row.tick) / rate;
    for (int i = 0; i < 4; ++i) x.l[i] = row.measured[i], x.duty[i] = row.duty[i], x.reference[i] = row.reference[i];
    s.push_back(x);
  }
  return s;
}

}  // namespace

// Eq. 3's forces are linear in the two masses: the regressor times any masses is inverse_dynamics with
// those masses, m_A does not enter links 1-3, and the regressor is the forces' derivative in each mass
// (central differences of inverse_dynamics).
TEST(Masses, TheForceRegressorIsEq3PerUnitMass) {
  const Robot& r = paper_robot();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> acc(-0.5, 0.5), mass(20, 120);
  int n = 0;
  for (const Pose& q : test::sample_poses(r, 200, 11)) {
    const Vec4 qdd(acc(rng), acc(rng), acc(rng), acc(rng));
    auto f = force_regressor(r, q, qdd);
    if (!f) continue;  // (a pose at the singularity)
    ++n;
    const double mM = mass(rng), mA = mass(rng);
    RobotSpec s = r.spec;
    s.m = mM, s.m_A = mA;
    const Robot rm = *make_robot(s);
    const Vec4 F = *inverse_dynamics(rm, q, qdd);
    const Vec4 Fr = mM * f->per_M + mA * f->per_A;
    EXPECT_LT((F - Fr).cwiseAbs().maxCoeff(), 1e-9 * (1 + F.cwiseAbs().maxCoeff()));
    for (int i = 0; i < 3; ++i) EXPECT_EQ(f->per_A[i], 0.0);
    // the derivatives by central differences, 1 kg either way
    for (int which = 0; which < 2; ++which) {
      RobotSpec up = s, down = s;
      (which ? up.m_A : up.m) += 1, (which ? down.m_A : down.m) -= 1;
      const Vec4 d = (*inverse_dynamics(*make_robot(up), q, qdd) - *inverse_dynamics(*make_robot(down), q, qdd)) / 2;
      const Vec4& want = which ? f->per_A : f->per_M;
      EXPECT_LT((d - want).cwiseAbs().maxCoeff(), 1e-9 * (1 + want.cwiseAbs().maxCoeff()));
    }
  }
  EXPECT_GT(n, 150);
}

// The designed move stays inside every limit for every mass of the box: each leg certified again here
// at the box's four corners and at its middle, and its ends inside the ranges by the design's margin.
TEST(Masses, TheDesignedMoveIsFeasibleForEveryMassOfTheBox) {
  const MassDesign& d = box_design();
  const Robot& r = paper_robot();
  for (int i = 0; i < 4; ++i)
    for (const Lengths* l : {&d.start, &d.end}) {
      EXPECT_GE((*l)[i], r.spec.length[i].min + 0.0025 - 1e-12);
      EXPECT_LE((*l)[i], r.spec.length[i].max - 0.0025 + 1e-12);
    }
  EXPECT_GE(d.cycles, 1);
  for (double mA : {kMassAMin, 0.5 * (kMassAMin + kMassAMax), kMassAMax})
    for (double mG : {kPayloadMin, 0.5 * (kPayloadMin + kPayloadMax), kPayloadMax}) {
      const Robot rm = machine(mA);
      for (int leg = 0; leg < 2; ++leg) {
        const Trajectory tr = leg ? Trajectory::link_space(rm, d.end, d.start, d.T_back) : Trajectory::link_space(rm, d.start, d.end, d.T_out);
        const Certificate c = *certify(rm, tr, mG);
        EXPECT_TRUE(c.feasible()) << "m_A " << mA << " m_G " << mG << " leg " << leg << ": " << describe(c);
      }
    }
}

// The test: 100 seeded runs of the designed move, each with its own payload (10-50 kg) and m_A
// (40-80 kg) drawn (seeded) and its own sensor noise, through the DCU core, the drives and the sensors
// in simulation; the estimator is given the robot file's masses (m 50, m_G 15, m_A 60 kg) and the
// telemetry alone. Every run: both masses observable and within 5 % of the simulation's; the stated
// 95 % intervals cover the truth in at least 90 of the 100 runs, each mass.
TEST(Masses, TheDesignedMoveRecoversTheMassesIn100SeededRuns) {
  const MassDesign& d = box_design();
  // (16 cycles, 6.2 min of moving each: the design asks for as many as it takes to 1 % of the lightest
  // masses, capped at 20; 16 keep the test within seconds and the payload's error within 4 standard errors)
  const int cycles = std::min(d.cycles, 16);
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> payloads(kPayloadMin, kPayloadMax), bases(kMassAMin, kMassAMax);
  int covered_M = 0, covered_A = 0, observable = 0, fit_covered_A = 0;
  double worst_G = 0, worst_M = 0, worst_A = 0, sum_se_G = 0, sum_se_A = 0, sum_z_M = 0, sum_z_A = 0;
  const auto t0 = std::chrono::steady_clock::now();
  constexpr int kRuns = 100;
  for (int run = 1; run <= kRuns; ++run) {
    const double mG = payloads(rng), mA = bases(rng);
    const Telemetry tel = simulate_legs(machine(mA), d.start, d.end, d.T_out, d.T_back, 2 * cycles, mG, unsigned(run));
    auto e = estimate_masses(paper_robot(), samples_of(tel));
    ASSERT_TRUE(e.ok()) << e.error().message;
    const double mM = paper_robot().spec.m + mG;
    EXPECT_TRUE(e->gripper.observable && e->payload.observable && e->base.observable) << "run " << run << ": " << e->base.why;
    if (!(e->gripper.observable && e->base.observable)) continue;
    ++observable;
    const double err_G = std::abs(e->payload.value - mG) / mG, err_A = std::abs(e->base.value - mA) / mA;
    EXPECT_LE(err_G, 0.05) << "run " << run << ": payload " << e->payload.value << " for " << mG << " kg";
    EXPECT_LE(err_A, 0.05) << "run " << run << ": m_A " << e->base.value << " for " << mA << " kg";
    worst_G = std::max(worst_G, err_G), worst_A = std::max(worst_A, err_A);
    worst_M = std::max(worst_M, std::abs(e->gripper.value - mM) / mM);
    covered_M += e->gripper.lo <= mM && mM <= e->gripper.hi;
    covered_A += e->base.lo <= mA && mA <= e->base.hi;
    fit_covered_A += std::abs(e->base.value - mA) <= 1.96 * e->base.stddev_fit;  // (without the model's own error)
    EXPECT_DOUBLE_EQ(e->payload.lo, e->gripper.lo - paper_robot().spec.m);
    sum_se_G += e->payload.stddev, sum_se_A += e->base.stddev;
    sum_z_M += (e->gripper.value - mM) / e->gripper.stddev, sum_z_A += (e->base.value - mA) / e->base.stddev;
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("  %d runs of %d cycles (%.1f s a cycle), %.1f s: worst error payload %.2f %% (mass at M %.2f %%), m_A %.2f %%;\n"
              "  95 %% intervals cover m + m_G in %d, m_A in %d (the fit's own, without the model's error, %d); mean standard error payload\n"
              "  %.3f kg, m_A %.3f kg; mean z %.2f, %.2f\n",
              kRuns, cycles, d.T_out + d.T_back, secs, 100 * worst_G, 100 * worst_M, 100 * worst_A, covered_M, covered_A, fit_covered_A,
              sum_se_G / kRuns, sum_se_A / kRuns, sum_z_M / kRuns, sum_z_A / kRuns);
  EXPECT_EQ(observable, kRuns);
  EXPECT_GE(covered_M, 90);
  EXPECT_GE(covered_A, 90);
}

// A cycle that never moves link 4 says nothing of m_A, and says so; the mass at M comes from links
// 1-3 alone (where m_A does not enter), still within 5 % and its interval over the truth.
TEST(Masses, ACycleThatLeavesLink4StillMakesMAUnobservable) {
  const Robot& r = paper_robot();
  const Lengths a{1.40, 1.45, 1.38, 0.95}, b{1.30, 1.62, 1.55, 0.95};
  ASSERT_TRUE(forward_kinematics(r, a).ok() && forward_kinematics(r, b).ok());
  PlanOptions po;
  po.law = Law::link_sine, po.payload = 30, po.figures = false, po.end_lengths = b;
  auto p = plan(r, a, forward_kinematics(r, b)->p_OM, po);
  ASSERT_TRUE(p.ok() && p->verdict == Plan::Verdict::feasible);
  po.end_lengths = a;
  auto q = plan(r, b, forward_kinematics(r, a)->p_OM, po);
  ASSERT_TRUE(q.ok() && q->verdict == Plan::Verdict::feasible);
  const double mG = 30, mA = 70;
  const Telemetry tel = simulate_legs(machine(mA), a, b, 1.05 * p->T, 1.05 * q->T, 16, mG, 7);
  auto e = estimate_masses(r, samples_of(tel));
  ASSERT_TRUE(e.ok()) << e.error().message;
  EXPECT_FALSE(e->base.observable);
  EXPECT_TRUE(std::isnan(e->base.value));
  EXPECT_NE(e->base.why.find("link 4"), std::string::npos) << e->base.why;
  EXPECT_FALSE(e->used[3]);
  ASSERT_TRUE(e->gripper.observable) << e->gripper.why;
  EXPECT_LE(std::abs(e->payload.value - mG) / mG, 0.05) << e->payload.value;
  EXPECT_LE(e->gripper.lo, 50 + mG);
  EXPECT_GE(e->gripper.hi, 50 + mG);
  std::printf("  link 4 still: m_A not observable (%s); payload %.3f +- %.3f kg for %.0f\n", e->base.why.c_str(), e->payload.value,
              e->payload.stddev, mG);
}

// An ordinary move, one way (the paper's initial reading to (0.1, 1.4, 0.2) m, link-sine at its least
// T): no rod is driven both against its load and with it, so neither mass is given a number; and the
// prediction of the same move says the same, where the designed cycle's predicts both.
TEST(Masses, AnOrdinaryMoveOneWayMakesNeitherMassObservable) {
  const Robot& r = paper_robot();
  PlanOptions po;
  po.law = Law::link_sine, po.payload = 15, po.figures = false;
  auto p = plan(r, Lengths{1.400, 1.500, 1.352, 0.903}, Vec3(0.1, 1.4, 0.2), po);
  ASSERT_TRUE(p.ok() && p->verdict != Plan::Verdict::no_duration);
  sim::SimOptions so;
  so.payload = 15, so.seed = 3;
  auto res = sim::simulate_closed_loop(r, p->trajectory, so);
  ASSERT_TRUE(res.ok());
  Telemetry tel;
  tel.rows = res->telemetry;
  auto e = estimate_masses(r, samples_of(tel));
  ASSERT_TRUE(e.ok()) << e.error().message;
  EXPECT_FALSE(e->gripper.observable);
  EXPECT_FALSE(e->payload.observable);
  EXPECT_FALSE(e->base.observable);
  EXPECT_NE(e->gripper.why.find("both against its load and with it"), std::string::npos) << e->gripper.why;
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(e->used[i]);
  // the predictions: this move, the same move out and back (an ordinary cycle), and the designed cycle
  const MassPrediction one_way = predict_masses(r, p->trajectory);
  EXPECT_FALSE(one_way.observable_M);
  EXPECT_FALSE(one_way.observable_A);
  const MassDesign& d = box_design();
  EXPECT_TRUE(d.one_cycle.observable_M && d.one_cycle.observable_A);
  EXPECT_TRUE(std::isfinite(d.one_cycle.condition));
  std::printf("  ordinary move, one way: conditioning %g, se m + m_G %g kg, m_A %g kg; designed cycle: conditioning %.3g, se %.3f kg, %.3f kg\n",
              one_way.condition, one_way.stddev_M, one_way.stddev_A, d.one_cycle.condition, d.one_cycle.stddev_M, d.one_cycle.stddev_A);
}

// The same ordinary move out and back, repeated, against the designed cycle, both simulated for as
// many legs with the robot file's masses: the ordinary cycle drives every rod both ways too, but where
// the two masses' effects on the rods differ little; the design's information is better conditioned
// and gives m_A a smaller standard error.
TEST(Masses, TheDesignIsBetterConditionedThanAnOrdinaryCycle) {
  const Robot& r = paper_robot();
  const Lengths l0{1.400, 1.500, 1.352, 0.903};
  PlanOptions po;
  po.law = Law::link_sine, po.payload = 15, po.figures = false;
  auto p = plan(r, l0, Vec3(0.1, 1.4, 0.2), po);
  ASSERT_TRUE(p.ok() && p->verdict != Plan::Verdict::no_duration);
  po.end_lengths = l0;
  auto q = plan(r, p->lk, forward_kinematics(r, l0)->p_OM, po);
  ASSERT_TRUE(q.ok() && q->verdict != Plan::Verdict::no_duration);
  auto ordinary = estimate_masses(r, samples_of(simulate_legs(r, l0, p->lk, p->T, q->T, 8, 15, 9)));
  const MassDesign& d = box_design();
  auto designed = estimate_masses(r, samples_of(simulate_legs(r, d.start, d.end, d.T_out, d.T_back, 8, 15, 9)));
  ASSERT_TRUE(ordinary.ok() && designed.ok());
  ASSERT_TRUE(designed->gripper.observable && designed->base.observable);
  EXPECT_LT(designed->condition, ordinary->condition);
  const double se_A_ordinary = ordinary->base.observable ? ordinary->base.stddev_fit : INFINITY;
  EXPECT_LT(designed->base.stddev_fit, se_A_ordinary);
  std::printf("  4 cycles each: ordinary (l0 <-> (0.1, 1.4, 0.2) m, %.1f s a cycle): conditioning %.3g, m + m_G %s, m_A %s;\n"
              "                 designed (%.1f s a cycle): conditioning %.3g, m + m_G %.2f +- %.3f kg, m_A %.2f +- %.3f kg (fit) (truth 65, 60)\n",
              p->T + q->T, ordinary->condition,
              ordinary->gripper.observable ? (std::to_string(ordinary->gripper.value) + " +- " + std::to_string(ordinary->gripper.stddev_fit)).c_str() : "not observable",
              ordinary->base.observable ? (std::to_string(ordinary->base.value) + " +- " + std::to_string(ordinary->base.stddev_fit)).c_str() : "not observable",
              d.T_out + d.T_back, designed->condition, designed->gripper.value, designed->gripper.stddev_fit, designed->base.value, designed->base.stddev_fit);
}

TEST(Masses, BadInputIsAnErrorNotANumber) {
  const Robot& r = paper_robot();
  std::vector<DriveSample> s(500);
  for (size_t k = 0; k < s.size(); ++k) s[k].t = 0.01 * double(k), s[k].l = {1.4, 1.5, 1.352, 0.903};
  EXPECT_TRUE(estimate_masses(r, s).ok());
  auto bad = [&](auto change) {
    std::vector<DriveSample> x = s;
    change(x);
    auto e = estimate_masses(r, x);
    return !e.ok() && e.error().code == Error::Code::invalid_argument;
  };
  EXPECT_TRUE(bad([](auto& x) { x[7].duty[2] = 1.5; }));
  EXPECT_TRUE(bad([](auto& x) { x[7].l[1] = std::nan(""); }));
  EXPECT_TRUE(bad([](auto& x) { x[7].t = x[6].t; }));
  EXPECT_TRUE(bad([](auto& x) { x.resize(100); }));  // 1 s
  EXPECT_TRUE(bad([](auto& x) { x[3].l[0] = -1; }));
  MassOptions o;
  o.window = 0;
  EXPECT_FALSE(estimate_masses(r, s, o).ok());
  std::vector<DriveSample> far = s;
  for (auto& x : far) x.l = {5, 5, 5, 5};
  auto e = estimate_masses(r, far);
  ASSERT_FALSE(e.ok());
  EXPECT_EQ(e.error().code, Error::Code::not_assemblable);
  MassDesignOptions d;
  d.payload_min = 20, d.payload_max = 10;
  EXPECT_FALSE(design_mass_move(r, d).ok());
}

// ---- the command line: tripod identify --masses --from CSV | LOG [--move N], --design ----

namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

const std::string& tmpdir() {
  static const std::string d = [] {
    char tmpl[] = "/tmp/tripod_masses_XXXXXX";
    return std::string(mkdtemp(tmpl));
  }();
  return d;
}

struct Ran {
  int code;
  std::string out, err;
};
Ran run_tripod(const std::string& args) {
  const std::string o = tmpdir() + "/stdout", e = tmpdir() + "/stderr";
  const std::string cmd = std::string(TRIPOD_BIN) + " --config " + std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml " + args + " >" + o +
                          " 2>" + e + " </dev/null";
  const int st = std::system(cmd.c_str());
  return Ran{WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(o), slurp(e)};
}

// a designed cycle's telemetry, simulated once for the command line's tests: payload 30 kg, m_A 70 kg
// (the robot file says 15 and 60), 6 cycles
const Telemetry& cli_telemetry() {
  static const Telemetry t = [] {
    const MassDesign& d = box_design();
    return simulate_legs(machine(70), d.start, d.end, d.T_out, d.T_back, 12, 30, 77);
  }();
  return t;
}

std::string write_csv(const Telemetry& t) {
  const std::string path = tmpdir() + "/run.csv";
  std::ofstream f(path);
  f << host::kTelemetryHeader << "\n";
  for (const auto& row : t.rows) f << tripod::io::csv_line(host::telemetry_columns(), host::telemetry_cells(row).data()) << "\n";
  return path;
}

// the same telemetry as a station's log holds it: one move a leg
std::string write_log(const Telemetry& t) {
  const std::string path = tmpdir() + "/station.sqlite";
  std::filesystem::remove(path);
  auto log = host::StationLog::create(path);
  EXPECT_TRUE(log.ok());
  int64_t id = 0;
  for (const Leg& leg : t.legs) {
    ++id;
    const double t0 = double(t.rows[leg.first].tick) / 1000;
    std::string preview = "p";
    preview += std::to_string(id);
    (*log)->move_start(id, t0, preview, "move", uint32_t(id));
    for (size_t k = leg.first; k <= leg.last; ++k) {
      const host::TelemetryRow& row = t.rows[k];
      dcu::wire::TelemetryMsg m;
      m.seq = row.seq, m.tick = row.tick, m.status = row.status, m.program = uint32_t(id);
      m.clock = uint64_t(std::llround(row.clock * 1000 * double(dcu::kClockUnit)));
      m.kappa = float(row.kappa);
      for (int i = 0; i < 4; ++i) m.measured[i] = float(row.measured[i]), m.reference[i] = float(row.reference[i]), m.duty[i] = float(row.duty[i]);
      m.ring = row.ring, m.moves = row.moves;
      (*log)->sample(double(row.tick) / 1000, m, false);
    }
    (*log)->move_end(id, double(t.rows[leg.last].tick) / 1000, "completed", t.rows[leg.first].seq, t.rows[leg.last].seq, leg.start_tick, "{}");
  }
  (*log)->commit();
  log.value().reset();  // (its writer finishes and closes the file)
  return path;
}

json parse(const Ran& r) {
  try {
    return json::parse(r.out);
  } catch (...) {
    ADD_FAILURE() << "not JSON: " << r.out << r.err;
    return json::object();
  }
}

}  // namespace

// The command line on a telemetry CSV and on a station's log of the same moves: both readers give the
// same samples, so the same masses; both within 5 % of the simulation's; --move of one leg is a move one
// way, and says so.
TEST(MassesCli, IdentifiesTheMassesFromATelemetryCsvAndAStationsLog) {
  const Telemetry& tel = cli_telemetry();
  const std::string csv = write_csv(tel), log = write_log(tel);
  const Ran a = run_tripod("identify --masses --from " + csv + " --json");
  ASSERT_EQ(a.code, 0) << a.err;
  const json ja = parse(a);
  ASSERT_TRUE(ja["payload"]["observable"].get<bool>()) << a.out;
  ASSERT_TRUE(ja["m_A"]["observable"].get<bool>()) << a.out;
  EXPECT_NEAR(ja["payload"]["value"].get<double>(), 30, 0.05 * 30);
  EXPECT_NEAR(ja["m_A"]["value"].get<double>(), 70, 0.05 * 70);
  EXPECT_NEAR(ja["gripper"]["value"].get<double>() - ja["payload"]["value"].get<double>(), 50, 1e-9);  // m, the robot file's
  const Ran b = run_tripod("identify --masses --from " + log + " --json");
  ASSERT_EQ(b.code, 0) << b.err;
  const json jb = parse(b);
  EXPECT_EQ(jb["samples"], ja["samples"]);
  // the same samples, the log's the DCU's floats and the CSV's printed (duties to 6 digits): the same
  // masses to a few hundredths of their standard error (which decides which nodes count as loaded)
  EXPECT_NEAR(jb["payload"]["value"].get<double>(), ja["payload"]["value"].get<double>(), 0.05 * ja["payload"]["stddev"].get<double>());
  EXPECT_NEAR(jb["m_A"]["value"].get<double>(), ja["m_A"]["value"].get<double>(), 0.05 * ja["m_A"]["stddev"].get<double>());
  // the log exported by tripod log export (its status in words, a column of text, left out): the
  // same lines as the CSV, so the same masses exactly
  const std::string exported = tmpdir() + "/exported.csv";
  std::filesystem::remove(exported);
  ASSERT_EQ(run_tripod("log export " + log + " --csv " + exported).code, 0);
  const Ran x = run_tripod("identify --masses --from " + exported + " --json");
  ASSERT_EQ(x.code, 0) << x.err;
  EXPECT_EQ(parse(x)["payload"]["value"], ja["payload"]["value"]);
  EXPECT_EQ(parse(x)["m_A"]["value"], ja["m_A"]["value"]);
  // the moves picked: all of them is the whole log; one leg is a move one way
  const Ran c = run_tripod("identify --masses --from " + log + " --move 1-" + std::to_string(tel.legs.size()) + " --json");
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_EQ(parse(c)["m_A"]["value"].get<double>(), jb["m_A"]["value"].get<double>());
  const Ran one = run_tripod("identify --masses --from " + log + " --move 2");
  ASSERT_EQ(one.code, 0) << one.err;
  EXPECT_NE(one.out.find("m_A (the tilting base's share at its hinge A): not observable"), std::string::npos) << one.out;
  EXPECT_NE(one.out.find("m + m_G (at the gripper M): not observable"), std::string::npos) << one.out;
  std::printf("%s", run_tripod("identify --masses --from " + csv).out.c_str());
  // --out: a robot file with the identified masses, the rest the robot file's; a move that made nothing
  // observable writes nothing
  const std::string out = tmpdir() + "/identified.yaml";
  std::filesystem::remove(out);
  const Ran w = run_tripod("identify --masses --from " + csv + " --out " + out + " --json");
  ASSERT_EQ(w.code, 0) << w.err;
  const auto back = tripod::io::load_robot(out);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_DOUBLE_EQ(back->spec.m_G, ja["payload"]["value"].get<double>());
  EXPECT_DOUBLE_EQ(back->spec.m_A, ja["m_A"]["value"].get<double>());
  EXPECT_EQ(back->spec.m, 50);
  EXPECT_EQ(back->spec.OB, tripod::test::paper_robot().spec.OB);
  const std::string none = tmpdir() + "/never.yaml";
  std::filesystem::remove(none);
  EXPECT_NE(run_tripod("identify --masses --from " + log + " --move 2 --out " + none).code, 0);
  EXPECT_FALSE(std::filesystem::exists(none));
}

TEST(MassesCli, DesignsAMoveInsideTheLimits) {
  const Ran r = run_tripod("identify --masses --design --payload-range 10,50 --m-A-range 40,80 --cycles 16 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = parse(r);
  EXPECT_EQ(j["cycles"], 16);
  EXPECT_TRUE(j["prediction"]["observable_gripper"].get<bool>());
  EXPECT_TRUE(j["prediction"]["observable_m_A"].get<bool>());
  const Robot& rb = paper_robot();
  for (const char* end : {"start", "end"})
    for (int i = 0; i < 4; ++i) {
      const double l = j[end]["l"][i].get<double>();
      EXPECT_GT(l, rb.spec.length[i].min);
      EXPECT_LT(l, rb.spec.length[i].max);
      EXPECT_NEAR(l, (std::string(end) == "start" ? box_design().start : box_design().end)[i], 1e-12);
    }
  const Ran t = run_tripod("identify --masses --design --payload-range 10,50 --m-A-range 40,80");
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_NE(t.out.find("tripod move --lengths "), std::string::npos) << t.out;
}

TEST(MassesCli, BadInputIsOneLineAndANonZeroExit) {
  const std::string csv = write_csv(cli_telemetry());
  const std::string cut = tmpdir() + "/cut.csv";
  {
    std::ofstream f(cut);
    f << "t,seq,tick,measured_l1,measured_l2,measured_l3,measured_l4\n0,1,1,1.4,1.5,1.35,0.9\n";
  }
  const struct {
    std::string args;
    int code;
  } cases[] = {
      {"identify --masses", 2},                                               // neither --from nor --design
      {"identify --masses --design --from " + csv, 2},                        // both
      {"identify --masses --move 3 --design", 2},                             // --move without --from
      {"identify --masses --from " + csv + " --move 2", 2},                   // --move on a CSV
      {"identify --masses --design --payload-range 50,10", 2},               // inverted
      {"identify --masses --design --m-A-range 0,10", 2},                    // no base
      {"identify --masses --design --cycles 2.5", 2},
      {"identify --masses --from " + csv + " --cycles 3", 2},                 // a design's option
      {"identify --masses --readings " + csv, 2},                             // the geometry's option
      {"identify --from " + csv, 2},                                          // --from without --masses
      {"identify --masses --from " + tmpdir() + "/absent.csv", 1},           // no file
      {"identify --masses --from " + cut, 1},                                 // no duties
  };
  for (const auto& c : cases) {
    const Ran r = run_tripod(c.args);
    EXPECT_EQ(r.code, c.code) << c.args << "\n" << r.out << r.err;
    EXPECT_TRUE(r.out.empty()) << c.args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.args << ": " << r.err;
    EXPECT_EQ(r.err.rfind("tripod: error: ", 0), 0u) << c.args << ": " << r.err;
  }
  // a log without that move
  const std::string log = write_log(cli_telemetry());
  const Ran r = run_tripod("identify --masses --from " + log + " --move 99");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("no move 99"), std::string::npos) << r.err;
}
