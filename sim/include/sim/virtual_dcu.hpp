#pragma once
// The virtual DCU: the DCU's own code (dcu::Unit: the core, the protocol, the command set, in float as on
// the target) on a simulated board (sim::Rig). `tripod dcu-sim` gives it a transport and the wall clock;
// the tests give it an in-memory link and simulated time.

#include <cstdint>
#include <memory>
#include <vector>

#include "dcu/unit.hpp"
#include "sim/rig.hpp"

namespace sim {

struct VirtualDcuOptions {
  VirtualDcuOptions() { rig.epos = true; }
  RigOptions rig;                    //!< seed, payload, faults (times from start-up), extra loads; the EPOS
                                     //!< on its serial line (on by default: the unit talks to it in frames)
  tripod::Lengths start{1.400, 1.500, 1.352, 0.903};  //!< the rods' lengths at start-up [m]
  bool keep_telemetry = false;       //!< keep every sample the unit made (for the tests)
  uint32_t watchdog_steps = 0;       //!< the link watchdog [ticks]; 0: the robot file's (host::dcu_config)
  //! The board's flash (dcu-sim --flash): the configuration's record kept there, used when it checks;
  //! a record that does not check, or `unconfigured`, starts the unit without a configuration. Neither:
  //! the unit configured from the robot file, as a host's CONFIG would.
  const std::vector<uint8_t>* record = nullptr;
  bool unconfigured = false;
};

class VirtualDcu {
 public:
  //! Not reentrant in spirit: like the unit on the board, it is large (keep one, or a few).
  static tripod::Outcome<std::unique_ptr<VirtualDcu>> make(const tripod::Robot& r, const VirtualDcuOptions& o,
                                                           const uint8_t key[dcu::wire::kKeySize], const dcu::Identity& id,
                                                           const uint8_t* entropy, size_t n);

  //! Runs the board up to tick k (the DCU's time k / rate), the main loop polled after every tick.
  void run_to(uint64_t k);
  uint64_t ticks() const { return ticks_; }
  double rate() const { return cfg_.rate_hz; }  // (the board's: a CONFIG of another rate is refused)
  double time() const { return double(ticks_) / cfg_.rate_hz; }
  //! A frame for the unit from `peer` (dropped while a lost-commands fault is in force). True when accepted.
  bool receive(const uint8_t* f, size_t n, uint32_t peer = 0);
  void receive_stream(const uint8_t* b, size_t n);
  size_t next_frame(uint8_t* out, uint32_t* peer = nullptr) { return unit_.next_frame(out, peer); }
  size_t next_stream(uint8_t* out) { return unit_.next_stream(out); }

  const dcu::Unit<float>& unit() const { return unit_; }
  const Rig& rig() const { return rig_; }
  const dcu::Outputs<float>& outputs() const { return out_; }
  //! The unit's configuration now (a CONFIG changes it).
  const dcu::Config<float>& config() const { return unit_.config(); }
  //! A record CONFIG made current since the last call (the board keeps it in flash).
  bool take_record(uint8_t out[dcu::record::kRecordSize]) { return unit_.take_record(out); }
  int commands_outside_limits() const { return outside_; }
  //! The largest change between one tick and the next of any rod's program speed (the speed the unit
  //! feeds forward, Outputs::feed), over ticks where one program runs [m/s]; its tick and link (1..4).
  struct SpeedStep {
    double step = 0;
    uint64_t tick = 0;
    int link = 0;
  };
  const SpeedStep& reference_speed_step() const { return step_; }
  //! The tick of the last accepted frame, and the first tick in the safe state after it (0: none).
  uint64_t last_frame_tick() const { return last_frame_; }
  uint64_t safe_tick() const { return safe_tick_; }
  //! The last tick at which a bridge drove a rod (a duty above 0 through a direction; 0: none).
  uint64_t last_driven_tick() const { return driven_tick_; }
  bool rig_ok() const { return rig_ok_; }
  const std::vector<dcu::Sample<float>>& samples() const { return samples_; }

 private:
  VirtualDcu(const tripod::Robot& r, const VirtualDcuOptions& o, const dcu::Config<float>& c);
  const tripod::Robot* r_;
  VirtualDcuOptions o_;
  dcu::Config<float> cfg_;
  Rig rig_;
  dcu::Unit<float> unit_;
  dcu::Outputs<float> out_{};
  uint64_t ticks_ = 0, last_frame_ = 0, safe_tick_ = 0, driven_tick_ = 0;
  uint32_t accepted_seen_ = 0;
  int outside_ = 0;
  SpeedStep step_;
  float rate_prev_[4]{};
  int ref_run_ = 0;  // ticks of one program running, in a row (a step needs two)
  uint32_t ref_program_ = 0;
  bool rig_ok_ = true;
  std::vector<dcu::Sample<float>> samples_;
};

}  // namespace sim
