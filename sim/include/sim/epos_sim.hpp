#pragma once
// A simulated Maxon EPOS 70/10 (first-generation EPOS) on its RS-232 line, for the tests and the simulated
// machine: the byte stream in and out with the protocol's handshakes ('O' ready and end acknowledgements,
// 'F' for a bad CRC or an unknown OpCode), ReadObject and WriteObject on an object dictionary with
// CANopen-like error codes, the CiA 402 state machine (a command the state does not allow is refused:
// the state stays), and profile position motion in encoder counts (trapezoidal within the profile's
// velocity, acceleration and deceleration; target reached within a window; halt; quick stop), homing
// mode (below), with faults that can be injected and reset. step(dt) advances time. Ordinary host C++.
//
// Independent of the DCU's client (dcu/epos.hpp) on purpose: its own constants, its own frame parsing,
// and its CRC computed the other way (CRC-16/XMODEM byte by byte over the words as big-endian bytes), so
// that the end-to-end tests check the client's CRC against a second implementation.
//
// The object dictionary (subindex 0 each; any other subindex: 0x06090011, any other index: 0x06020000):
//   0x1001 error register (ro, u8)    0x603F error code (ro, u16)     0x6040 controlword (rw, u16)
//   0x6041 statusword (ro, u16)       0x6060 modes of operation (rw)   0x6061 modes display (ro)
//   0x6064 position actual (ro, i32)  0x6067 position window (rw)      0x607A target position (rw, i32)
//   0x607F max profile velocity (rw)  0x6081 profile velocity [rpm]    0x6083/0x6084 profile acc./dec. [rpm/s]
//   0x6085 quick stop deceleration [rpm/s]
//   0x607C home offset (rw, i32)      0x6098 homing method (rw, i8)    0x6099 homing speeds: sub 0 (ro) 2,
//   sub 1 speed for switch search, sub 2 speed for zero search [rpm]   0x609A homing acceleration [rpm/s]
// A write to a read-only object: 0x06010002; a value outside the object's range: 0x06090030.
//
// Two positions: the motor's true position (true_position(), in a frame fixed to the machine, where the
// home switch and the travel limits are) and the encoder's count (position(), object 0x6064), which
// differ by an arbitrary amount from power-up (EposParams::power_up_offset) until a homing sets the zero.
//
// Homing mode (0x6060 = 6), three methods of maxon's numbering (any other 0x6098 value is refused as out
// of range here; the drive has more: limit switches, index pulses, current thresholds):
// - 35, actual position: at the start, the count where it stands becomes the home offset; no motion.
// - 23, home switch positive speed (27: negative): the motor turns at the switch-search speed (0x6099
//   sub 1) until it passes the home switch, a point at EposParams::home_switch; then back at the
//   zero-search speed (sub 2) until it passes it again, where the count becomes the home offset (latched
//   at the switch exactly); then it stops. Speeds change at the homing acceleration (0x609A).
// Started by the controlword's bit 4 (rising edge; its falling edge, or the halt bit, interrupts it),
// reported in the statusword: bit 12 homing attained, bit 13 homing error, bit 10 at a standstill with
// no homing running (CiA 402's combinations), bit 15 position referenced (in every mode, until a new
// homing starts or the drive is power cycled). A switch that is absent (home_switch_present false) or
// behind the motor is searched for ever; a travel limit reached first is a homing error, as is
// inject_homing_error().

#include <cstddef>
#include <cstdint>
#include <deque>
#include <vector>

#include "dcu/epos.hpp"

namespace sim {

struct EposParams {
  double counts_per_rev = 2048;          // encoder counts per motor revolution (4 x 512 lines)
  uint32_t max_profile_velocity = 25000; // 0x607F at power-up [rpm]
  uint32_t max_acceleration = 1000000;   // the largest profile acceleration or deceleration taken [rpm/s]
  uint32_t position_window = 20;         // 0x6067: target reached within this [counts]
  int8_t mode = 3;                       // 0x6060 at power-up (profile velocity: a client must set it)
  double init_time = 0.1;                // not ready to switch on this long after power-up [s]
  double frame_timeout = 0.5;            // a frame (or an awaited acknowledgement) not completed within
                                         // this is dropped [s] (object 0x2005, 500 ms by default)
  uint8_t node_id = 1;                   // frames for node 0 or this node are taken
  double position = 0;                   // the motor's true position at power-up [counts]
  double power_up_offset = 0;            // the count minus the true position, from power-up until a homing
                                         // sets the zero [counts]
  double home_switch = 0;                // the home switch, in the true frame [counts]
  bool home_switch_present = true;       // false: a search never finds it
  double travel_min = -1e300, travel_max = 1e300;  // a homing that reaches these (true frame) fails [counts]
};

class EposSim {
 public:
  //! The CiA 402 states, as the DCU's client reads them (dcu/epos.hpp; the simulator is never in
  //! `unknown`), with their names written once there
  using State = dcu::epos::State;
  static const char* state_name(State s) { return dcu::epos::state_name(s); }
  //! Where the line stands: waiting for a frame's OpCode, its (Len - 1) byte, its body (data and CRC);
  //! or, the answer's OpCode sent, waiting for the master's ready 'O'; or, the answer sent, for its end 'O'.
  enum class Line : uint8_t { opcode, len, body, ready_ack, end_ack };

  struct Counters {
    uint32_t frames = 0;               // frames taken (CRC good)
    uint32_t crc_errors = 0;           // frames refused for their CRC ('F')
    uint32_t unknown_opcodes = 0;      // OpCodes refused ('F')
    uint32_t frame_timeouts = 0;       // frames dropped, incomplete, after frame_timeout
    uint32_t answers_refused = 0;      // answers the master did not acknowledge with 'O'
    uint32_t sdo_errors = 0;           // accesses answered with a nonzero error code
    uint32_t refused_transitions = 0;  // state-machine commands the state did not allow
    uint32_t setpoints = 0;            // new set-points taken
    uint32_t target_writes = 0;        // writes of 0x607A taken
    uint32_t homings = 0;              // homings started
  };

  explicit EposSim(const EposParams& p = {});

  // the serial line
  void receive(const uint8_t* bytes, size_t n);
  void receive(const std::vector<uint8_t>& bytes) { receive(bytes.data(), bytes.size()); }
  size_t transmit(uint8_t* out, size_t cap);  // up to cap bytes; the rest stays queued
  std::vector<uint8_t> transmit();            // everything queued
  size_t pending() const { return tx_.size(); }
  Line line() const { return rx_; }

  //! Time: the power-up, the motion, the fault reaction, the frame timeout.
  void step(double dt);

  //! A fault (error code, e.g. 0x8611 following error): Fault reaction active (the motor stops on the
  //! quick-stop ramp), then Fault, until a fault reset (controlword bit 7, rising edge).
  void inject_fault(uint16_t error_code = 0x8611);
  //! A homing under way ends with a homing error (statusword bit 13), stopping on the homing acceleration.
  void inject_homing_error();
  //! The supply switched off and on: the drive starts again as at power-up (state, mode, objects, the
  //! count at the true position plus power_up_offset, the reference lost); its counters and its true
  //! position stay.
  void power_cycle();

  // the object dictionary directly (the same paths the frames take); the answer's error code
  uint32_t read_object(uint16_t index, uint8_t subindex, uint32_t& value) const;
  uint32_t write_object(uint16_t index, uint8_t subindex, uint32_t value);

  State state() const { return st_; }
  uint16_t statusword() const;
  uint16_t controlword() const { return cw_; }
  int8_t mode() const { return mode_; }
  double position() const { return pos_; }  // the count (0x6064) [counts]
  double true_position() const { return pos_ - shift_; }  // in the machine's frame [counts]
  double velocity() const { return vel_; }  // [counts/s]
  bool referenced() const { return referenced_; }  // a homing attained since power-up (statusword bit 15)
  bool homing() const { return hm_ == Hm::search || hm_ == Hm::back; }  // a homing moving towards its zero
  int8_t homing_method() const { return method_; }
  uint32_t homing_speed(int sub) const { return sub == 1 ? hs1_ : hs2_; }  // [rpm]
  uint32_t homing_acceleration() const { return ha_; }  // [rpm/s]
  int32_t home_offset() const { return home_offset_; }  // [counts]
  int32_t target() const { return target_; }  // the set-point in progress [counts]
  uint32_t profile_velocity() const { return pv_; }
  uint32_t profile_acceleration() const { return pa_; }
  uint32_t profile_deceleration() const { return pd_; }
  uint16_t error_code() const { return error_code_; }
  const Counters& counters() const { return n_; }
  const EposParams& params() const { return p_; }

  //! CRC-16/XMODEM (polynomial 0x1021, initial 0, no reflection, no final xor), byte by byte.
  static uint16_t crc_xmodem(const uint8_t* bytes, size_t n);
  //! The CRC of a frame's words (header and data, without the CRC word): XMODEM over their big-endian bytes.
  static uint16_t crc_words(const uint16_t* words, size_t n);

 private:
  using Rx = Line;
  void take(uint8_t b);
  void opcode(uint8_t b);
  void process();
  void control(uint16_t cw);
  void enter(State s);
  void advance(double h);
  void home(double h);
  void start_homing();
  void setpoint();
  double k() const { return p_.counts_per_rev / 60.0; }  // counts/s per rpm

  EposParams p_;
  Counters n_{};
  double t_ = 0;
  // the line
  Rx rx_ = Rx::opcode;
  double since_byte_ = 0;
  uint8_t op_ = 0;
  std::vector<uint8_t> body_;      // (Len - 1), the data words and the CRC as received
  size_t need_ = 0;
  std::vector<uint8_t> answer_;    // the answer after its OpCode: (Len - 1), data, CRC
  std::deque<uint8_t> tx_;
  // the drive
  State st_ = State::not_ready;
  uint16_t cw_ = 0;
  int8_t mode_ = 3;
  uint32_t max_pv_ = 25000, pv_ = 1000, pa_ = 10000, pd_ = 10000, qd_ = 10000, window_ = 20;
  uint32_t sp_pv_ = 1000, sp_pa_ = 10000, sp_pd_ = 10000;  // the profile as it stood at the set-point
  int32_t target_obj_ = 0;         // 0x607A
  int32_t target_ = 0;             // the set-point being executed
  bool moving_ = false;            // a set-point is being executed
  int32_t pending_ = 0;
  bool pending_valid_ = false;     // a set-point buffered behind the one executing (bit 5 clear)
  bool ack_ = false;               // statusword bit 12
  bool following_error_ = false;   // statusword bit 13
  uint16_t error_code_ = 0;
  uint8_t error_register_ = 0;
  double pos_ = 0, vel_ = 0;
  double shift_ = 0;               // the count minus the true position
  // homing: its objects; at the start, a copy of them; where it stands
  enum class Hm : uint8_t { idle, search, back, done };  // idle: not started, interrupted, or failed
  Hm hm_ = Hm::idle;
  int8_t method_ = 35;             // (the simulator's power-up value)
  uint32_t hs1_ = 100, hs2_ = 10, ha_ = 1000;
  int32_t home_offset_ = 0;
  int8_t hm_method_ = 35;
  uint32_t hm_v1_ = 100, hm_v2_ = 10, hm_a_ = 1000;
  int32_t hm_offset_ = 0;
  double hm_dir_ = 1;              // the search's direction
  bool attained_ = false, homing_error_ = false, referenced_ = false;
};

}  // namespace sim
