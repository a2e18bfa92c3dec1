#pragma once
// Processor in the loop: the DCU firmware (build/firmware/tripod-dcu-pil.elf) in QEMU's netduinoplus2,
// the simulated board (sim::Rig) in lockstep with it over USART1, one frame each way per control tick,
// and the host link (USART2) as a byte stream for a host session. QEMU runs with -icount, so that the
// firmware's SysTick counts its instructions: each outputs frame carries the cycles of the step before.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dcu/core.hpp"
#include "firmware/plant_link.hpp"
#include "sim/rig.hpp"

namespace sim {

struct PilOptions {
  std::string qemu = "qemu-system-arm";
  std::string firmware;                    //!< the PIL image (ELF)
  int icount_shift = 3;                    //!< QEMU's -icount shift: 2^shift ns of virtual time an instruction
  RigOptions rig;
  tripod::Lengths start{1.400, 1.500, 1.352, 0.903};
  float speed = 1;                         //!< what the firmware tells the host (DCU time per wall-clock time)
  double timeout = 10;                     //!< a frame from the firmware within this [s], else it has failed
  //! The host link's bytes into the firmware a tick: a serial line's rate (921 600 baud: 92 bytes a
  //! millisecond), so that the firmware sees its link as on the board, whatever QEMU's own pace.
  int host_bytes_per_tick = 92;
  //! Each step's instructions (the step, the whole interrupt) kept for instructions_trace().
  bool keep_trace = false;
  //! The configuration's flash sector at start: this record's bytes (a record a CONFIG left, or a
  //! damaged one), erased with `unconfigured`, else the robot file's record (host::dcu_record).
  std::vector<uint8_t> record;
  bool unconfigured = false;
};

//! Flash and RAM an ELF image takes (its allocated sections: flash holds the code, the constants and
//! .data's initial values; RAM .data and .bss, the stack apart).
struct ImageSize {
  uint64_t flash = 0, ram = 0;
};
tripod::Outcome<ImageSize> image_size(const std::string& elf);

class Pil {
 public:
  //! Starts QEMU with the firmware and the key (provisioned as scripts/flash.sh does), and waits for it
  //! to be ready.
  static tripod::Outcome<std::unique_ptr<Pil>> start(const tripod::Robot& r, const PilOptions& o, const uint8_t key[32]);
  ~Pil();

  //! One control tick in lockstep: the sensors to the firmware, its outputs to the plant. An error when
  //! a line is down (link), the firmware stopped answering (timeout) or ran its fault handler (fault), or
  //! the rods cannot be assembled (not_assemblable); kept (failure()), and returned by every later step.
  tripod::Outcome<void> step();
  uint64_t ticks() const { return ticks_; }
  //! What the firmware's main loop has cost so far and its stack's high-water mark (between ticks).
  tripod::Outcome<fw::plant::Stats> stats();
  double rate() const { return cfg_.rate_hz; }

  //! The host link: bytes from the firmware's USART2 (non-blocking), and to it (queued, and let in at
  //! the line's rate, host_bytes_per_tick a tick).
  long host_read(uint8_t* out, size_t cap);
  void host_write(const uint8_t* p, size_t n);
  size_t host_queued() const { return host_tx_.size(); }

  const fw::plant::Outputs& outputs() const { return out_; }
  const Rig& rig() const { return rig_; }
  int commands_outside_limits() const { return outside_; }
  //! Instructions per control step, from SysTick under -icount (the steps after the first).
  double instructions_mean() const { return n_ ? sum_ / double(n_) : 0; }
  double instructions_max() const { return max_; }
  //! ... and the whole control interrupt, the plant link's frames included (the board's ADC and PWM)
  double isr_instructions_mean() const { return n_ ? isr_sum_ / double(n_) : 0; }
  double isr_instructions_max() const { return isr_max_; }
  uint64_t instructions_count() const { return n_; }
  struct StepCost {
    uint64_t tick;
    float step, isr;  // instructions
    uint32_t status;
  };
  const std::vector<StepCost>& instructions_trace() const { return trace_; }
  const std::optional<tripod::Error>& failure() const { return failure_; }
  //! Sensors frames sent again for want of an answer within 0.2 s.
  uint64_t resent() const { return resent_; }
  //! QEMU's main loop woken through its monitor, an answer being 2 ms late.
  uint64_t kicks() const { return kicks_; }
  //! The last configuration's record the firmware stored (its flash: the plant keeps it), and how many it
  //! stored; empty and 0 when none.
  const std::vector<uint8_t>& stored_record() const { return stored_; }
  int stores() const { return stores_; }

 private:
  Pil(const tripod::Robot& r, const PilOptions& o, const dcu::Config<float>& c);
  tripod::Outcome<void> read_frame(uint8_t* type, std::vector<uint8_t>& frame);
  tripod::Error failed(tripod::Error::Code code, const std::string& why) { return *(failure_ = tripod::Error{code, why}); }
  void kick();
  //! What the firmware sent on its host and EPOS lines, read now into host_rx_ and epos_rx_: QEMU's
  //! serial line writes a byte at a time, and once its socket holds a few hundred unread bytes its writer
  //! waits, holding QEMU's lock, while this waits for the plant's answer: neither would go on.
  void drain();
  //! Where the processor is, from QEMU's monitor ("PC 0x08001234, xPSR ..."): for a firmware that stopped answering.
  std::string where();
  // start()'s steps: the temporary folder with the key's and the configuration's sectors, QEMU's
  // command line, QEMU started, its four sockets connected, HELLO and READY
  tripod::Outcome<void> make_folder(const uint8_t key[32], const uint8_t* robot_record, size_t robot_record_size);
  std::vector<std::string> qemu_args() const;
  tripod::Outcome<void> launch(std::vector<std::string> args);
  tripod::Outcome<void> connect_sockets();
  tripod::Outcome<void> handshake();
  // step()'s steps: the host link's bytes in, the EPOS line and the sensors read, the sensors sent, the
  // answer awaited (sent again while it does not come), the outputs applied, the EPOS answered, the cost
  tripod::Outcome<void> feed_host();
  tripod::Outcome<dcu::Inputs<float>> sense(double t);
  tripod::Outcome<void> send_sensors(const dcu::Inputs<float>& in, fw::plant::Sensors& s, uint8_t (&e)[48], size_t& m);
  tripod::Outcome<void> await_outputs(uint32_t tick, const uint8_t* e, size_t m);
  void apply_outputs(const fw::plant::Sensors& s, double t);
  tripod::Outcome<void> answer_epos();
  void count_cost();
  const tripod::Robot* r_;
  PilOptions o_;
  dcu::Config<float> cfg_;
  Rig rig_;
  std::string dir_;
  int pid_ = -1, plant_ = -1, host_ = -1, epos_ = -1, monitor_ = -1;
  std::vector<uint8_t> plant_buf_, host_tx_;
  std::vector<uint8_t> host_rx_, epos_rx_;
  std::vector<uint8_t> stored_;
  int stores_ = 0;  // read from QEMU while this waits on the plant (drain())
  fw::plant::Outputs out_{};
  uint64_t ticks_ = 0;
  uint32_t status_ = 0;
  int outside_ = 0;
  double sum_ = 0, max_ = 0, isr_sum_ = 0, isr_max_ = 0;
  uint64_t n_ = 0, resent_ = 0, kicks_ = 0;
  std::vector<StepCost> trace_;
  std::optional<tripod::Error> failure_;
};

}  // namespace sim
