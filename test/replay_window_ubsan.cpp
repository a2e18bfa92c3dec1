// The replay window (dcu/src/wire.cpp) against a model written from its rule, under UBSan with every
// finding fatal: a number is fresh when it is above the highest seen, or less than 64 below it and not
// yet seen. Every edge is walked (0 to 70 below the highest, jumps of 1 to 70 up), so an off-by-one at
// the window's edge either answers differently from the model or shifts by 64, which UBSan stops.
// Built and run by replay_window_ubsan.sh (ctest replay_window_ubsan).
#include <cstdio>
#include <cstdlib>
#include <random>
#include <set>

#include "dcu/wire.hpp"

namespace {
struct Model {
  std::set<uint32_t> seen;
  uint32_t highest = 0;
  bool fresh(uint32_t s) const { return s != 0 && (s > highest || (highest - s < 64 && !seen.count(s))); }
  void accept(uint32_t s) {
    seen.insert(s);
    if (s > highest) highest = s;
  }
};
int failures = 0;
void check(bool ok, const char* what, uint32_t s, uint32_t hi) {
  if (!ok && failures++ < 10) std::printf("FAIL %s: seq %u, highest %u\n", what, s, hi);
}
}  // namespace

int main() {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 400; ++trial) {
    dcu::wire::ReplayWindow w;
    Model m;
    uint32_t top = 1;
    for (int step = 0; step < 300; ++step) {
      // a candidate: somewhere from 70 below the highest to 70 above it
      const int off = int(rng() % 141) - 70;
      const int64_t c = int64_t(top) + off;
      if (c <= 0) continue;
      const uint32_t s = uint32_t(c);
      const bool f = w.fresh(s);
      check(f == m.fresh(s), "fresh", s, m.highest);
      if (f) {
        w.accept(s);
        m.accept(s);
        top = m.highest;
      }
    }
    // every number from 70 below the highest up: as the model says
    for (uint32_t b = 0; b <= 70 && b < m.highest; ++b) check(w.fresh(m.highest - b) == m.fresh(m.highest - b), "edge", m.highest - b, m.highest);
  }
  std::printf("%s: replay window against its model, %d disagreement(s)\n", failures ? "FAILED" : "passed", failures);
  return failures ? 1 : 0;
}
