// Speed of the core: kinematics, positioning, service area. Run: build/bin/bench_core
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "../src/sample_batch.hpp"
#include "tripod/planner.hpp"
#include "tripod/positioning.hpp"
#include "tripod/workspace.hpp"

using namespace tripod;

namespace {

const Robot& robot() {
  static const Robot r = *make_robot(paper_spec());
  return r;
}

// poses inside the service area, seeded
const std::vector<Pose>& poses() {
  static const std::vector<Pose> ps = [] {
    std::vector<Pose> out;
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> ux(-1.1, 1.1), uy(0.1, 1.7), uz(-1.2, 1.6);
    while (out.size() < 1024) {
      const Vec3 p(ux(rng), uy(rng), uz(rng));
      const IntervalSet f = feasible_phi(robot(), p);
      if (!f.is_empty()) out.push_back(Pose{p, 0.5 * (f[0].lo + f[0].hi)});
    }
    return out;
  }();
  return ps;
}

void BM_InverseKinematics(benchmark::State& st) {
  const auto& ps = poses();
  size_t i = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(inverse_kinematics(robot(), ps[i++ & 1023]));
  }
}
BENCHMARK(BM_InverseKinematics);

void BM_ForwardKinematics(benchmark::State& st) {
  std::vector<Lengths> ls;
  for (const auto& q : poses()) ls.push_back(inverse_kinematics(robot(), q));
  size_t i = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(forward_kinematics(robot(), ls[i++ & 1023]));
  }
}
BENCHMARK(BM_ForwardKinematics);

void BM_Jacobian(benchmark::State& st) {
  const auto& ps = poses();
  size_t i = 0;
  for (auto _ : st) benchmark::DoNotOptimize(jacobian(robot(), ps[i++ & 1023]));
}
BENCHMARK(BM_Jacobian);

void BM_Contains(benchmark::State& st) {
  const auto& ps = poses();
  size_t i = 0;
  for (auto _ : st) benchmark::DoNotOptimize(contains(robot(), ps[i++ & 1023].p_OM));
}
BENCHMARK(BM_Contains);

void BM_PositionReachable(benchmark::State& st) {
  const auto& ps = poses();
  const Lengths l0{1.400, 1.500, 1.352, 0.903};
  size_t i = 0;
  for (auto _ : st) benchmark::DoNotOptimize(position(robot(), l0, ps[i++ & 1023].p_OM));
}
BENCHMARK(BM_PositionReachable)->Unit(benchmark::kMicrosecond);

void BM_PositionUnreachable(benchmark::State& st) {
  const Lengths l0{1.400, 1.500, 1.352, 0.903};
  for (auto _ : st) benchmark::DoNotOptimize(position(robot(), l0, Vec3(0.3, 1.5, -0.7)));
}
BENCHMARK(BM_PositionUnreachable)->Unit(benchmark::kMillisecond);

// the service-area volume with its error estimate, n = 256 (the default): well inside 0.5 %
void BM_Volume(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(volume(robot(), std::nullopt, static_cast<int>(st.range(0))));
}
BENCHMARK(BM_Volume)->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond);

// planning one move at a given T: positioning, the law, the certified check over the whole duration and
// the figures on samples (arguments: law, sampling step of the figures in ms)
void BM_PlanMove(benchmark::State& st) {
  const Lengths l0{1.400, 1.500, 1.352, 0.903};
  PlanOptions o;
  o.law = static_cast<Law>(st.range(0));
  o.T = 12.0, o.payload = 15, o.dt = static_cast<double>(st.range(1)) / 1000, o.find_least_T = false;
  for (auto _ : st) benchmark::DoNotOptimize(plan(robot(), l0, Vec3(0.1, 1.4, 0.2), o));
  st.SetLabel(law_name(o.law));
}
BENCHMARK(BM_PlanMove)->Args({0, 50})->Args({1, 50})->Args({2, 50})->Args({0, 10})->Unit(benchmark::kMicrosecond);

// the measure: planning one move at a given T, no figures (positioning, the law, the certified
// check)
void BM_PlanMoveCertified(benchmark::State& st) {
  const Lengths l0{1.400, 1.500, 1.352, 0.903};
  PlanOptions o;
  o.law = static_cast<Law>(st.range(0));
  o.T = 12.0, o.payload = 15, o.find_least_T = false, o.figures = false;
  for (auto _ : st) benchmark::DoNotOptimize(plan(robot(), l0, Vec3(0.1, 1.4, 0.2), o));
  st.SetLabel(law_name(o.law));
}
BENCHMARK(BM_PlanMoveCertified)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond);

// the certified check alone (certify.hpp) of the benchmark move at T = 12 s, and at its least feasible
// T, where the rod speed touches its limit (arguments: law, 0 or 1 for the least T; the fastest law's
// own timing is its least T)
void BM_Certify(benchmark::State& st) {
  const Lengths l0{1.400, 1.500, 1.352, 0.903};
  PlanOptions o;
  o.law = static_cast<Law>(st.range(0));
  o.payload = 15;
  if (st.range(1) == 0) o.T = 12.0, o.find_least_T = false;
  const Plan p = *plan(robot(), l0, Vec3(0.1, 1.4, 0.2), o);
  Certificate c;
  for (auto _ : st) benchmark::DoNotOptimize(c = *certify(robot(), p.trajectory, 15));
  st.SetLabel(std::string(law_name(o.law)) + (st.range(1) ? " at the least T, " : " at 12 s, ") +
              std::to_string(c.intervals) + " sub-intervals");
}
BENCHMARK(BM_Certify)->Args({0, 0})->Args({1, 0})->Args({2, 0})->Args({0, 1})->Args({1, 1})->Args({2, 1})->Args({3, 1})->Unit(benchmark::kMicrosecond);

// the checks' block kernel alone: 32 samples of the benchmark move's link-sine law per call, by each
// instruction set this processor runs (argument: the kernel's index, widest first)
void BM_SampleBlock(benchmark::State& st) {
  const int k = static_cast<int>(st.range(0));
  if (k >= detail::kernel_count()) {
    st.SkipWithError("no such kernel on this processor");
    return;
  }
  const Lengths l0{1.400, 1.500, 1.352, 0.903};
  PlanOptions o;
  o.T = 12.0, o.payload = 15, o.find_least_T = false;
  const Plan p = *plan(robot(), l0, Vec3(0.1, 1.4, 0.2), o);
  detail::SampleBlock b;
  b.n = detail::kBlock;
  for (int j = 0; j < detail::kBlock; ++j) b.t[j] = 0.05 * (j + 100);
  const detail::Kernel kern = detail::kernel(k);
  for (auto _ : st) {
    kern.evaluate(robot(), p.trajectory, 15, b);
    benchmark::DoNotOptimize(b.clean[0]);
  }
  st.SetLabel(kern.name);
  st.SetItemsProcessed(st.iterations() * detail::kBlock);
}
BENCHMARK(BM_SampleBlock)->Arg(0)->Arg(1)->Arg(2)->Arg(3);

// the whole of `tripod plan --T auto`: with the certified least feasible duration
void BM_PlanMoveAutoT(benchmark::State& st) {
  const Lengths l0{1.400, 1.500, 1.352, 0.903};
  PlanOptions o;
  o.law = static_cast<Law>(st.range(0));
  o.payload = 15;
  for (auto _ : st) benchmark::DoNotOptimize(plan(robot(), l0, Vec3(0.1, 1.4, 0.2), o));
  st.SetLabel(law_name(o.law));
}
BENCHMARK(BM_PlanMoveAutoT)->Arg(0)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond);

void BM_InverseDynamics(benchmark::State& st) {
  const auto& ps = poses();
  const Vec4 qdd(0.1, -0.2, 0.3, 0.05);
  size_t i = 0;
  for (auto _ : st) benchmark::DoNotOptimize(inverse_dynamics(robot(), ps[i++ & 1023], qdd, 15));
}
BENCHMARK(BM_InverseDynamics);

// the 7.1 s move's forces held over 1 ms steps (taken at each step's middle), and its start
struct ForwardCase {
  std::vector<Vec4> F;
  DynState s0;
};
const ForwardCase& forward_case() {
  static const ForwardCase c = [] {
    ForwardCase c;
    const Lengths l0{1.400, 1.500, 1.352, 0.903}, lk{1.55, 1.42, 1.48, 1.05};
    const Trajectory tr = Trajectory::link_space(robot(), l0, lk, 7.1);
    for (int k = 0; k < 7100; ++k) {
      const MotionState m = tr.at((k + 0.5) * 1e-3);
      c.F.push_back(*inverse_dynamics(robot(), m.q, m.qdd, 15));
    }
    const MotionState m0 = tr.at(0);
    c.s0.q << m0.q.p_OM, m0.q.phi;
    return c;
  }();
  return c;
}

// the paper's 7.1 s move at a 1 ms fixed step (RK4, forces held over each step)
void BM_ForwardSimulation(benchmark::State& st) {
  const ForwardCase& c = forward_case();
  for (auto _ : st) {
    DynState s = c.s0;
    for (int k = 0; k < 7100; ++k) s = rk4_step(robot(), s, 1e-3, c.F[k], 15);
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_ForwardSimulation)->Unit(benchmark::kMillisecond);

// the same move and holds by Stormer-Verlet: one evaluation of the geometry per step
void BM_ForwardSimulationVerlet(benchmark::State& st) {
  const ForwardCase& c = forward_case();
  for (auto _ : st) {
    VerletIntegrator v(robot(), c.s0, 15);
    for (int k = 0; k < 7100; ++k) v.step(1e-3, c.F[k]);
    benchmark::DoNotOptimize(v.state());
  }
}
BENCHMARK(BM_ForwardSimulationVerlet)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
