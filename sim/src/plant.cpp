#include "sim/plant.hpp"

#include <algorithm>
#include <cmath>

namespace sim {

void Actuator::step(double u, double F, double h) {
  u = std::clamp(u, -1.0, 1.0);
  double target = 0;
  stalled = false;
  if (u != 0) {
    const double against = u > 0 ? F : -F;  // the load the motor drives against
    if (against >= p.force_stall) {
      stalled = true;
    } else {
      const double load = std::clamp(against / p.force_rated, 0.0, 1.0);
      target = u * (p.speed_unloaded - (p.speed_unloaded - p.speed_full_load) * load);
    }
  }
  v += (target - v) * std::min(1.0, h / p.tau);
  l += v * h;
  // end stops
  if (l > p.l_max) l = p.l_max, v = std::min(v, 0.0), stalled = stalled || u > 0;
  if (l < p.l_min) l = p.l_min, v = std::max(v, 0.0), stalled = stalled || u < 0;
  const double load = std::clamp(std::abs(F) / p.force_rated, 0.0, 1.5);
  current = stalled ? std::abs(u) * p.current_locked
                    : std::abs(u) * (p.current_noload + (p.current_rated - p.current_noload) * load);
}

double HBridge::output(double duty, bool in_a, bool in_b) const {
  if (fault || in_a == in_b) return 0;  // shut down, or braked
  return in_a ? std::clamp(duty, 0.0, 1.0) : -std::clamp(duty, 0.0, 1.0);
}

void HBridge::update(bool in_a, bool in_b, double current, double h) {
  if (fault) {
    if (!in_a && !in_b) fault = false, over_for = 0;  // reset by toggling the inputs low
    return;
  }
  over_for = current > current_limit ? over_for + h : 0;
  if (over_for >= trip_time) fault = true;
}

namespace {

// a unit-variance, near-Gaussian deviate from one 64-bit draw: the sum of four 16-bit uniforms
// (Irwin-Hall), centred and scaled; cheap enough for four sensors at every control step
double near_gaussian(std::mt19937_64& rng) {
  const uint64_t u = rng();
  const double sum = double(u & 0xFFFF) + double((u >> 16) & 0xFFFF) + double((u >> 32) & 0xFFFF) + double(u >> 48);
  return (sum / 65536.0 - 2.0) * 1.7320508075688772;  // var of each uniform 1/12: sqrt(12 / 4)
}

}  // namespace

uint16_t Sensor::read(double l, std::mt19937_64& rng) const {
  const double n = noise_counts * near_gaussian(rng);
  double c;
  switch (wire) {
    case Wire::open: c = std::abs(n); break;           // wiper open, pulled down
    case Wire::short_to_supply: c = 4095 - std::abs(n); break;
    default: c = (l - l0) / scale + n; break;
  }
  return static_cast<uint16_t>(std::clamp(std::lround(c), 0L, 4095L));
}

void Platform::step(double target, double v_max, double a_max, bool halt, double h) {
  // trapezoidal profile: brake to a stop when halted, else towards the target within v_max, a_max
  double want;
  if (halt) {
    want = 0;
  } else {
    const double e = target - angle;
    const double v_stop = std::sqrt(2 * a_max * std::abs(e));  // the fastest rate that can still stop
    want = std::copysign(std::min(v_max, v_stop), e);
  }
  const double dv = std::clamp(want - rate, -a_max * h, a_max * h);
  rate += dv;
  angle += rate * h;
}

bool Platform::target_reached(double target) const { return std::abs(target - angle) < 1e-4 && std::abs(rate) < 1e-3; }

}  // namespace sim
