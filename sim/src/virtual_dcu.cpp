#include "sim/virtual_dcu.hpp"

#include "host/dcu_config.hpp"

namespace sim {

VirtualDcu::VirtualDcu(const tripod::Robot& r, const VirtualDcuOptions& o, const dcu::Config<float>& c)
    : r_(&r), o_(o), cfg_(c), rig_(r, o.rig, o.start) {
  if (o.watchdog_steps) cfg_.watchdog_steps = o.watchdog_steps;
}

tripod::Outcome<std::unique_ptr<VirtualDcu>> VirtualDcu::make(const tripod::Robot& r, const VirtualDcuOptions& o,
                                                              const uint8_t key[dcu::wire::kKeySize], const dcu::Identity& id,
                                                              const uint8_t* entropy, size_t n) {
  using tripod::Error;
  if (!(o.rig.control_rate >= 100 && o.rig.control_rate <= 10000) || o.rig.plant_substeps < 1 || o.rig.plant_substeps > 100)
    return Error{Error::Code::invalid_argument, "dcu-sim: 100 Hz to 10 kHz control, 1 to 100 plant steps"};
  if (auto m = tripod::check_payload(o.rig.payload, "dcu-sim: payload"); !m) return m.error();
  for (int i = 0; i < 4; ++i)
    if (!r.spec.length[i].contains(o.start[i]))
      return Error{Error::Code::invalid_argument, "dcu-sim: --start: link " + std::to_string(i + 1) + " outside its range"};
  auto made = host::dcu_contents(r);
  if (!made) return made.error();
  dcu::record::Contents rec = *made;
  if (double(rec.core.rate_hz) != o.rig.control_rate)
    return Error{Error::Code::invalid_argument, "dcu-sim: the control rate must be the robot file's dcu.rate_hz"};
  std::unique_ptr<VirtualDcu> v(new VirtualDcu(r, o, rec.core));
  rec.core = v->cfg_;  // (a watchdog of the options')
  bool ok = false;
  if (o.unconfigured) {
    ok = v->unit_.init_unconfigured(key, id, entropy, n, float(o.rig.control_rate), o.rig.epos);
  } else if (o.record) {
    dcu::record::Contents c;
    if (dcu::record::decode(o.record->data(), o.record->size(), c) != dcu::record::Check::ok)
      ok = v->unit_.init_unconfigured(key, id, entropy, n, float(o.rig.control_rate), o.rig.epos);
    else
      ok = v->unit_.init(c, key, id, entropy, n, o.rig.epos);
  } else {
    ok = v->unit_.init(rec, key, id, entropy, n, o.rig.epos);
  }
  if (!ok) return Error{Error::Code::internal, "dcu-sim: the unit refused its configuration"};
  if (!v->rig_.read<float>(0)) return Error{Error::Code::not_assemblable, "dcu-sim: --start: the lengths cannot be assembled"};
  return v;
}

bool VirtualDcu::receive(const uint8_t* f, size_t n, uint32_t peer) {
  if (rig_.lost_commands(time())) return false;
  return unit_.receive(f, n, peer);
}

void VirtualDcu::receive_stream(const uint8_t* b, size_t n) {
  if (rig_.lost_commands(time())) return;
  unit_.receive_stream(b, n);
}

void VirtualDcu::run_to(uint64_t k) {
  while (ticks_ < k && rig_ok_) {
    const double t = time();
    const auto sensed = rig_.read<float>(t);
    if (!sensed) {
      rig_ok_ = false;
      break;
    }
    const dcu::Inputs<float>& in = *sensed;
    const uint32_t before = out_.status;
    if (unit_.accepted() != accepted_seen_) accepted_seen_ = unit_.accepted(), last_frame_ = ticks_;
    out_ = unit_.tick(in);
    ++ticks_;
    // a program starts: its noise from the seed (simulate does the same), so that a move's run does not
    // depend on when the host started it
    if ((out_.status & dcu::kRunning) && !(before & dcu::kRunning)) rig_.reseed();
    outside_ += outside_limits(unit_.config(), out_);
    {
      const bool running = out_.status & dcu::kRunning;
      const uint32_t prog = unit_.core().program();
      ref_run_ = running && prog == ref_program_ ? ref_run_ + 1 : running ? 1 : 0;
      ref_program_ = prog;
      for (int i = 0; i < 4; ++i) {
        const double d = std::abs(double(out_.feed[i]) - double(rate_prev_[i]));
        if (ref_run_ >= 2 && d > step_.step) step_ = {d, ticks_, i + 1};
        rate_prev_[i] = out_.feed[i];
      }
    }
    for (int i = 0; i < 4; ++i)
      if (out_.duty[i] > 0 && out_.in_a[i] != out_.in_b[i]) driven_tick_ = ticks_;
    if ((out_.status & dcu::kFaultLatched) && !(before & dcu::kFaultLatched)) safe_tick_ = ticks_;
    if (o_.keep_telemetry && out_.sample_ready) samples_.push_back(out_.sample);
    rig_.apply(out_, t);
    unit_.poll();
    if (o_.rig.epos) {
      // the EPOS's line: what the client sends, and what the drive answered within this period
      uint8_t b[64];
      size_t n;
      while ((n = unit_.epos_transmit(b, sizeof b))) rig_.epos_in(b, n);
      while ((n = rig_.epos_out(b, sizeof b))) unit_.epos_receive(b, n);
    }
  }
}

}  // namespace sim
