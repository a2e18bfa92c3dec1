#include "sim/rig.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "tripod/dynamics.hpp"

namespace sim {

using tripod::Lengths;
using tripod::Vec4;

const char* fault_name(Fault::Kind k) {
  switch (k) {
    case Fault::Kind::sensor_open: return "sensor-open";
    case Fault::Kind::sensor_short: return "sensor-short";
    case Fault::Kind::stall: return "stall";
    case Fault::Kind::overload: return "overload";
    case Fault::Kind::lost_commands: return "lost-commands";
    case Fault::Kind::turntable: return "turntable";
    case Fault::Kind::epos_line: return "epos-line";
  }
  return "?";
}

tripod::Outcome<Fault> parse_fault(const std::string& s) {
  const tripod::Error bad{tripod::Error::Code::invalid_argument, "expected KIND:LINK@T or KIND@T"};
  // (a blank anywhere is refused, before or after a word alike: strtod would skip a leading one)
  if (s.find_first_of(" \t\n\r\f\v") != std::string::npos) return bad;
  Fault f;
  const auto at = s.find('@');
  if (at == std::string::npos) return bad;
  std::string head = s.substr(0, at), tail = s.substr(at + 1);
  char* end = nullptr;
  f.t = std::strtod(tail.c_str(), &end);
  if (tail.empty() || *end != 0 || !std::isfinite(f.t) || f.t < 0 || f.t > 1e6) return bad;
  std::string kind = head;
  const auto colon = head.find(':');
  if (colon != std::string::npos) {
    kind = head.substr(0, colon);
    const std::string link = head.substr(colon + 1);
    if (link.size() != 1 || link[0] < '1' || link[0] > '4') return bad;
    f.link = link[0] - '0';
  }
  for (auto k : {Fault::Kind::sensor_open, Fault::Kind::sensor_short, Fault::Kind::stall, Fault::Kind::overload,
                 Fault::Kind::lost_commands, Fault::Kind::turntable, Fault::Kind::epos_line})
    if (kind == fault_name(k)) {
      f.kind = k;
      const bool whole = k == Fault::Kind::lost_commands || k == Fault::Kind::turntable || k == Fault::Kind::epos_line;
      if (whole != (colon == std::string::npos)) return bad;
      return f;
    }
  return bad;
}

template <class S>
int outside_limits(const dcu::Config<S>& c, const dcu::Outputs<S>& out) {
  int bad = 0;
  for (int i = 0; i < 4; ++i) {
    const double d = double(out.duty[i]);
    const bool bad_duty = !(d >= 0 && d <= 1) || (out.in_a[i] && out.in_b[i]) || d * double(c.v_nominal) > double(c.v_limit) * (1 + 1e-6);
    const double lm = double(out.length[i]);
    // (the rod of an end search goes past its soft limit, as SEEK means it to, at a duty up to its bound)
    const bool seeking = i + 1 == out.seek_link && d <= double(dcu::kSeekDutyMax) * (1 + 1e-6);
    const bool into_limit = !seeking && ((out.in_a[i] && d > 0 && lm >= double(c.l_max[i]) - double(c.soft_margin)) ||
                                         (out.in_b[i] && d > 0 && lm <= double(c.l_min[i]) + double(c.soft_margin)));
    const bool unsafe = (out.status & dcu::kFaultLatched) && d > 0;
    bad += bad_duty || into_limit || unsafe;
  }
  if (!(double(out.turntable_target) >= double(c.turntable_min) && double(out.turntable_target) <= double(c.turntable_max))) ++bad;
  return bad;
}
template int outside_limits<float>(const dcu::Config<float>&, const dcu::Outputs<float>&);
template int outside_limits<double>(const dcu::Config<double>&, const dcu::Outputs<double>&);

double turntable_counts_per_rad(const tripod::Robot& r) { return r.spec.dcu.encoder_counts_per_rev * r.spec.dcu.gear / (2 * M_PI); }

Rig::Rig(const tripod::Robot& r, const RigOptions& o, const Lengths& start) : r_(&r), o_(o), rng_(o.seed) {
  if (o.epos) {
    EposParams ep;
    const double k = turntable_counts_per_rad(r);
    ep.counts_per_rev = r.spec.dcu.encoder_counts_per_rev;
    ep.power_up_offset = o.turntable_power_up_offset * k;
    ep.home_switch = o.turntable_home_switch * k;
    ep.home_switch_present = o.turntable_home_switch_present;
    if (o.turntable_travel < 1e300) ep.travel_min = -o.turntable_travel * k, ep.travel_max = o.turntable_travel * k;
    epos_ = std::make_unique<EposSim>(ep);
  }
  for (int i = 0; i < 4; ++i) {
    const auto& rg = r.spec.length[i];
    // the potentiometers as the robot file maps them (what the DCU believes), and as they are
    sensors_[i].scale = r.spec.sensor[i].gain * (1 + o.sensor_error[i].gain);
    sensors_[i].l0 = r.spec.sensor[i].offset + o.sensor_error[i].offset;
    if (o.sensor_error[i].noise >= 0) sensors_[i].noise_counts = o.sensor_error[i].noise;
    act_[i].p.speed_unloaded = r.spec.speed_unloaded;
    act_[i].p.speed_full_load = r.spec.speed_full_load;
    act_[i].p.force_rated = r.spec.force_max;
    act_[i].p.l_min = rg.min, act_[i].p.l_max = rg.max;
    act_[i].l = std::clamp(start[i], rg.min, rg.max);
  }
}

bool Rig::lost_commands(double t) const {
  for (const Fault& f : o_.faults)
    if (f.kind == Fault::Kind::lost_commands && t >= f.t) return true;
  return false;
}

Lengths Rig::lengths() const { return {act_[0].l, act_[1].l, act_[2].l, act_[3].l}; }
Lengths Rig::rates() const { return {act_[0].v, act_[1].v, act_[2].v, act_[3].v}; }

void Rig::epos_in(const uint8_t* bytes, size_t n) {
  if (epos_) to_epos_.insert(to_epos_.end(), bytes, bytes + n);
}

size_t Rig::epos_out(uint8_t* out, size_t cap) {
  const size_t n = std::min(cap, to_dcu_.size());
  std::copy(to_dcu_.begin(), to_dcu_.begin() + long(n), out);
  to_dcu_.erase(to_dcu_.begin(), to_dcu_.begin() + long(n));
  return n;
}

bool Rig::at_rest() const {
  for (const auto& a : act_)
    if (std::abs(a.v) >= 1e-4) return false;
  return true;
}

template <class S>
tripod::Outcome<dcu::Inputs<S>> Rig::read(double t) {
  dcu::Inputs<S> in;
  // faults due now
  for (const Fault& f : o_.faults) {
    if (t < f.t) continue;
    const int i = f.link - 1;
    switch (f.kind) {
      case Fault::Kind::sensor_open: sensors_[i].wire = Sensor::Wire::open; break;
      case Fault::Kind::sensor_short: sensors_[i].wire = Sensor::Wire::short_to_supply; break;
      case Fault::Kind::stall: jammed_[i] = true; break;
      case Fault::Kind::overload: break;  // applied with the loads
      case Fault::Kind::lost_commands: break;  // the caller's
      case Fault::Kind::turntable:
        if (epos_ && !epos_fault_done_) epos_->inject_fault(0x8611), epos_fault_done_ = true;  // following error
        break;
      case Fault::Kind::epos_line: break;  // in epos_in(), epos_out()
    }
  }
  // the mechanism: pose from the rods, loads from eq. 3 with the payload
  const Lengths l = lengths();
  Vec4 ld;
  for (int i = 0; i < 4; ++i) ld[i] = act_[i].v;
  auto q = tripod::forward_kinematics(*r_, l);
  if (!q) return tripod::Error{tripod::Error::Code::not_assemblable, "the rods reached lengths that cannot be assembled"};
  q_ = *q;
  // rates from the rods' rates (the inverse Jacobian), then the loads by eq. 3
  F_ = Vec4::Zero();
  if (auto Ji = tripod::inverse_jacobian(*r_, q_)) {
    const Vec4 qd = *Ji * ld;
    const double hc = 1 / o_.control_rate;
    qdd_ += 0.1 * ((qd - qd_prev_) / hc - qdd_);  // a light filter on the differenced rates
    qd_prev_ = qd;
    if (auto f = tripod::inverse_dynamics(*r_, q_, qdd_, o_.payload)) F_ = *f;
  }
  for (int i = 0; i < 4; ++i) in.adc[i] = sensors_[i].read(act_[i].l, rng_), in.diag_fault[i] = bridge_[i].fault;
  in.turntable_angle = S(platform_.angle);
  return in;
}
template tripod::Outcome<dcu::Inputs<float>> Rig::read<float>(double);
template tripod::Outcome<dcu::Inputs<double>> Rig::read<double>(double);

template <class S>
void Rig::apply(const dcu::Outputs<S>& out, double t) {
  const double hp = 1 / (o_.control_rate * o_.plant_substeps);
  for (int s = 0; s < o_.plant_substeps; ++s) {
    for (int i = 0; i < 4; ++i) {
      const double u = bridge_[i].output(double(out.duty[i]), out.in_a[i], out.in_b[i]);
      double Fi = F_[i];
      const double dir = u > 0 ? 1 : u < 0 ? -1 : 0;
      Fi += dir * o_.extra_load[i];
      for (const Fault& f : o_.faults)
        if (f.kind == Fault::Kind::overload && f.link == i + 1 && t >= f.t) Fi += dir * f.force;
      if (jammed_[i]) {
        act_[i].v = 0;
        act_[i].stalled = true;
        act_[i].current = std::abs(u) * act_[i].p.current_locked;
      } else {
        act_[i].step(u, Fi, hp);
      }
      bridge_[i].update(out.in_a[i], out.in_b[i], act_[i].current, hp);
    }
    if (!epos_)
      platform_.step(double(out.turntable_target), double(out.turntable_velocity), double(out.turntable_acceleration),
                     out.turntable_halt, hp);
  }
  if (epos_) {
    // the line, a control period's bytes each way (8N1: ten bits a byte), then the drive's motion
    const double dt = 1 / o_.control_rate, per = o_.epos_baud / 10 * dt;
    bool dead = false;
    for (const Fault& f : o_.faults) dead = dead || (f.kind == Fault::Kind::epos_line && t >= f.t);
    credit_in_ = std::min(credit_in_ + per, per + 1);
    size_t n = std::min(to_epos_.size(), size_t(credit_in_));
    if (!dead) epos_->receive(to_epos_.data(), n);
    to_epos_.erase(to_epos_.begin(), to_epos_.begin() + long(n));
    credit_in_ -= double(n);
    epos_->step(dt);
    credit_out_ = std::min(credit_out_ + per, per + 1);
    uint8_t b[64];
    n = epos_->transmit(b, std::min(sizeof b, size_t(credit_out_)));
    credit_out_ -= double(n);
    if (!dead) to_dcu_.insert(to_dcu_.end(), b, b + n);
    const double k = turntable_counts_per_rad(*r_);
    platform_.angle = epos_->true_position() / k;  // (the machine's angle: the count differs by the zero homing set)
    platform_.rate = epos_->velocity() / k;
  }
}
template void Rig::apply<float>(const dcu::Outputs<float>&, double);
template void Rig::apply<double>(const dcu::Outputs<double>&, double);

}  // namespace sim
