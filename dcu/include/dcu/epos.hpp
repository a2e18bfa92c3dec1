#pragma once
// The DCU's client of the turntable's positioning controller, a Maxon EPOS 70/10 (first-generation EPOS)
// in profile position mode, commanded over RS-232. Freestanding like the rest of dcu/: no heap, no
// exceptions, no I/O, no virtual calls, float only, fixed buffers; non-blocking, driven from the DCU's
// main loop: command() with the DCU's wishes, receive() and transmit() with the serial line's bytes,
// tick() once per main-loop period. One request is outstanding at a time.
//
// The protocol (EPOS Communication Guide, first generation; each word and byte is checked against worked
// examples in test/epos_test.cpp):
// - A frame is a sequence of 16-bit words: word 0 = (OpCode << 8) | (Len - 1), Len data words, then the
//   CRC word. ReadObject: OpCode 0x10, Len 2: [Index, (NodeID << 8) | SubIndex]. WriteObject: OpCode 0x11,
//   Len 4: [Index, (NodeID << 8) | SubIndex, data low word, data high word]. The answer: OpCode 0x00,
//   [error code low, error code high] and, for a read, [data low, data high]. Node ID 0 is the controller
//   on the serial line itself.
// - The CRC: CRC-CCITT (polynomial 0x1021, initial value 0), bit by bit over the frame's words from word 0
//   to the CRC word, each word most significant bit first, the CRC word itself taken as 0 (the Guide's
//   CalcFieldCRC). That is CRC-16/XMODEM over the words as big-endian bytes, without the zero word.
// - On the wire the words go low byte first, except the header: the sender sends the OpCode byte and
//   waits for the receiver's 'O' (0x4F, ready); then it sends the (Len - 1) byte, the data words and the
//   CRC word; the receiver answers 'O' (CRC good) or 'F' (0x46, CRC bad, or an unknown OpCode). The EPOS
//   then sends its answer frame the same way, the DCU answering 'O' to its OpCode and 'O' or 'F' after
//   its CRC.
// - Timing (for the reader; the code counts tick() calls only): at 115200 baud, 8N1, a byte takes 87 us.
//   A ReadObject with its answer and the four acknowledgements is 20 bytes (1.7 ms), a WriteObject 18
//   bytes (1.6 ms), plus the EPOS's processing between them. The EPOS drops a frame not completed within
//   its RS-232 frame timeout (object 0x2005, 500 ms by default).
//
// What the client does: it reads the statusword first and brings the drive from whatever state it finds
// to Operation enabled in profile position mode (0x6060 = 1, checked in 0x6061; then Shutdown, Switch
// on, Enable operation, each from the state that allows it, the statusword read after each); it writes
// the profile's velocity, acceleration, deceleration and quick-stop deceleration when they change; for
// each new target (a change of more than kDeadbandCounts, or the halt released) it writes 0x607A and
// performs the new-set-point handshake (controlword 0x003F: absolute, change at once; the drive's
// acknowledgement in statusword bit 12; then bit 4 cleared, 0x000F); a halt is the controlword's bit 8
// (0x010F). When idle it polls the statusword and the actual position every poll_ticks ticks.
//
// Faults: a bad CRC, an 'F' or a malformed answer retries the request up to kRetries times (after the
// line has fallen quiet for a tick), then counts a fault; no answer within timeout_ticks ticks is a fault
// at once; an answer with a nonzero error code (the drive refused a value) is a fault. A fault of the
// link or of a value is latched until reset_fault(); meanwhile the client halts the drive if it can and
// only polls. A fault the drive reports (statusword bit 3) lasts as long as the drive reports it;
// reset_fault() then sends the fault reset (controlword bit 7, rising edge) and enables the drive again.
// Every value command() is given is checked: a target, velocity or acceleration that is not finite, not
// positive where it must be, or outside what the units can hold is never sent; the client keeps the last
// valid command and stands (halt) until a valid one arrives.
//
// Homing (CiA 402 homing mode, 0x6060 = 6; the sequence of maxon's Application Note "Device Programming",
// "Homing Mode", as libEPOS follows it: mode 6, 0x6098, controlword 0x000F then 0x001F, then bits 12 and
// 13): home() asks for it. The client first stands the drive (halt, at a standstill: bit 10),
// writes the method (0x6098), the speeds (0x6099 sub 1: the search for the switch, sub 2: the search for
// the zero), the acceleration (0x609A) and the home offset (0x607C), switches to homing mode (checked in
// 0x6061), and starts it with the controlword's bit 4 (rising edge, 0x001F, held high while it runs: its
// falling edge would interrupt it). It then watches the statusword: bit 13 is a homing error; bits 12
// (homing attained) and 10 (target reached: at a standstill) together are success. Either way it halts the
// drive (0x010F) and returns to profile position mode, checked, before it sends any target again. No
// target is sent from the request to the return. While the DCU asks for a halt the homing does not start
// (its time-out runs on); a halt after the start interrupts it (aborted). No success within the request's
// time-out is timed_out; a fault of the drive or the link, or a value the drive refuses, aborts it. The
// drive's statusword bit 15 (position referenced to home position) is watched always: a drive that stops
// reporting it (reset, power cycled) is no longer homed. With Config::require_homing the client sends no
// target before homed(): the drive stands.

#include <cstddef>
#include <cstdint>

namespace dcu::epos {

// frames
constexpr uint8_t kOpAnswer = 0x00, kOpRead = 0x10, kOpWrite = 0x11;
constexpr uint8_t kAckOk = 0x4F;    // 'O'
constexpr uint8_t kAckFail = 0x46;  // 'F'
constexpr int kMaxData = 8;         // data words of a frame the client takes (its answers have 2 or 4)
constexpr int kMaxFrameWords = kMaxData + 2;
constexpr int kRetries = 3;         // retries of a request after a bad CRC, an 'F' or a malformed answer
constexpr int32_t kDeadbandCounts = 4;  // a target change of more than this is a new set-point [counts]

// objects (index; subindex 0)
constexpr uint16_t kErrorRegister = 0x1001, kErrorCode = 0x603F, kControlword = 0x6040, kStatusword = 0x6041,
                   kModes = 0x6060, kModesDisplay = 0x6061, kPositionActual = 0x6064, kTargetPosition = 0x607A,
                   kProfileVelocity = 0x6081, kProfileAcceleration = 0x6083, kProfileDeceleration = 0x6084,
                   kQuickStopDeceleration = 0x6085;
constexpr int8_t kProfilePosition = 1;  // 0x6060's value for profile position mode
// homing: the objects (0x6099 has subindices 1 and 2; the others subindex 0) and the mode
constexpr uint16_t kHomeOffset = 0x607C, kHomingMethod = 0x6098, kHomingSpeeds = 0x6099, kHomingAcceleration = 0x609A;
constexpr uint8_t kSubSwitchSearch = 1, kSubZeroSearch = 2;  // 0x6099: speed for switch search, for zero search
constexpr int8_t kHomingMode = 6;  // 0x6060's value for homing mode

// statusword bits
constexpr uint16_t kSwReadyToSwitchOn = 1u << 0, kSwSwitchedOn = 1u << 1, kSwOperationEnabled = 1u << 2,
                   kSwFault = 1u << 3, kSwVoltageEnabled = 1u << 4, kSwQuickStop = 1u << 5,  // active low
                   kSwSwitchOnDisabled = 1u << 6, kSwWarning = 1u << 7, kSwOffsetCurrent = 1u << 8,
                   kSwRemote = 1u << 9, kSwTargetReached = 1u << 10, kSwInternalLimit = 1u << 11,
                   kSwSetpointAck = 1u << 12, kSwFollowingError = 1u << 13, kSwReferenced = 1u << 15;
// bits 12 and 13 in homing mode (in profile position mode: the set-point's acknowledgement, following error)
constexpr uint16_t kSwHomingAttained = 1u << 12, kSwHomingError = 1u << 13;
// controlword bits and the state machine's commands
constexpr uint16_t kCwSwitchOn = 1u << 0, kCwEnableVoltage = 1u << 1, kCwQuickStop = 1u << 2,  // active low
                   kCwEnableOperation = 1u << 3, kCwNewSetpoint = 1u << 4, kCwChangeImmediately = 1u << 5,
                   kCwRelative = 1u << 6, kCwFaultReset = 1u << 7, kCwHalt = 1u << 8;
constexpr uint16_t kCmdShutdown = 0x0006, kCmdSwitchOn = 0x0007, kCmdEnableOperation = 0x000F,
                   kCmdDisableVoltage = 0x0000, kCmdQuickStop = 0x0002, kCmdDisableOperation = 0x0007,
                   kCmdFaultReset = 0x0080;
constexpr uint16_t kCmdSetpoint = kCmdEnableOperation | kCwNewSetpoint | kCwChangeImmediately;  // 0x003F
constexpr uint16_t kCwHomingStart = 1u << 4;  // bit 4 in homing mode: its rising edge starts, its falling edge stops
constexpr uint16_t kCmdHomingStart = kCmdEnableOperation | kCwHomingStart;  // 0x001F

// the answer's error codes (CANopen SDO abort codes and maxon's own)
constexpr uint32_t kErrNone = 0, kErrReadOnly = 0x06010002, kErrNoObject = 0x06020000, kErrRange = 0x06090030,
                   kErrSubindex = 0x06090011, kErrCommand = 0x0F00FFBF, kErrNodeId = 0x0F00FFB9;

// the CiA 402 states, from the statusword
enum class State : uint8_t {
  unknown,  // no statusword read yet, or a pattern none of the others has
  not_ready,
  switch_on_disabled,
  ready_to_switch_on,
  switched_on,
  operation_enabled,
  quick_stop_active,
  fault_reaction_active,
  fault
};
State decode(uint16_t statusword);
const char* state_name(State s);

//! The homing methods the client uses (0x6098), in maxon's numbering for the first-generation EPOS (and
//! the EPOS2): maxon's EPOS Command Library, Definitions.h: HM_ACTUAL_POSITION = 35,
//! HM_HOME_SWITCH_POSITIVE_SPEED = 23, HM_HOME_SWITCH_NEGATIVE_SPEED = 27; the same in libEPOS, written
//! for an EPOS 24/1 from the EPOS Firmware Specification (April 2006). These are DSP 402 v2's numbers;
//! later editions of CiA 402, and the EPOS4, number "homing on the current position" 37, which the
//! first-generation EPOS does not list.
enum class HomingMethod : int8_t {
  home_switch_positive = 23,  // towards the home switch at positive speed; the zero at its edge
  home_switch_negative = 27,  // the same at negative speed
  actual_position = 35        // where it stands: no motion
};

//! A homing request. Speeds and acceleration are the turntable's (converted with the Config's factors);
//! every value is checked, and written, whatever the method.
struct Homing {
  HomingMethod method = HomingMethod::actual_position;
  float switch_speed = 0;       // 0x6099 sub 1: the search for the switch [rad/s] (> 0)
  float zero_speed = 0;         // 0x6099 sub 2: the search for the zero, the switch approached again [rad/s] (> 0)
  float acceleration = 0;       // 0x609A: acceleration and deceleration while homing [rad/s^2] (> 0)
  float home_offset = 0;        // 0x607C: the angle the home position is given [rad] (as the simulator
                                // takes it; the EPOS also has 0x2081 "home position": check which of the
                                // two sets the count on the machine before relying on a nonzero offset)
  uint32_t timeout_ticks = 0;   // not homed within this many tick() calls of home(): timed out (>= 1)
};

//! How the last homing stands or ended.
enum class HomingState : uint8_t {
  not_homed,  // none since init(), or the drive no longer reports its position referenced (bit 15)
  homing,     // asked for and under way
  homed,      // attained, back in profile position mode, and the drive reports its position referenced
  error,      // the drive reported a homing error (statusword bit 13 in homing mode)
  timed_out,  // not attained within the request's time-out
  aborted     // interrupted by a halt, a fault of the drive or of the link, or a value the drive refused
};
const char* homing_state_name(HomingState s);

//! The CRC of a frame of n words (header, data, CRC word): the Guide's CalcFieldCRC over all n words,
//! the last one (the CRC field) taken as 0 whatever it holds.
uint16_t frame_crc(const uint16_t* words, size_t n);

//! A frame: word[0] the header, word[1..len] the data, word[len + 1] the CRC.
struct Frame {
  uint16_t word[kMaxFrameWords]{};
  uint8_t len = 0;  // data words
  uint8_t opcode() const { return uint8_t(word[0] >> 8); }
  size_t words() const { return size_t(len) + 2; }
  uint16_t crc() const { return word[len + 1]; }
};
//! A frame of `len` data words (1..kMaxData) with its CRC; false (out unchanged) when len is out of range.
bool make_frame(uint8_t opcode, const uint16_t* data, int len, Frame& out);
Frame read_object(uint16_t index, uint8_t subindex, uint8_t node = 0);
Frame write_object(uint16_t index, uint8_t subindex, uint32_t value, uint8_t node = 0);
//! The frame's bytes in the order they go on the wire (the acknowledgements between them aside): the
//! OpCode, Len - 1, each data word low byte first, the CRC low byte first. 0 when cap is too small.
size_t wire_bytes(const Frame& f, uint8_t* out, size_t cap);

struct Config {
  float counts_per_rad = 0;          // encoder counts per turntable radian (e.g. 4 * 512 * 100 / (2 pi))
  float velocity_rpm_per_rad_s = 0;  // EPOS profile velocity units (motor rpm) per turntable rad/s
  float accel_rpm_s_per_rad_s2 = 0;  // profile acceleration units (rpm/s) per rad/s^2
  uint32_t timeout_ticks = 50;       // no answer for this many tick() calls: a link fault
  uint32_t poll_ticks = 10;          // read statusword and actual position every this many ticks when idle
  bool require_homing = false;       // no target is sent before homed(): the drive stands until then
};

struct Counters {
  uint32_t frames_sent = 0;       // request frames sent (retries included)
  uint32_t answers = 0;           // answers taken (CRC good, well formed)
  uint32_t crc_errors = 0;        // answers whose CRC did not match (the DCU answered 'F')
  uint32_t f_answers = 0;         // 'F' from the EPOS (to the OpCode, or after the CRC)
  uint32_t timeouts = 0;          // requests with no answer within timeout_ticks
  uint32_t retries = 0;           // requests sent again
  uint32_t failures = 0;          // requests given up after kRetries retries (a link fault)
  uint32_t bad_answers = 0;       // an unexpected byte instead of an acknowledgement, an answer of a wrong
                                  // OpCode or length
  uint32_t sdo_errors = 0;        // answers with a nonzero error code (the drive refused the access)
  uint32_t refused_commands = 0;  // command() calls with a value not finite or out of range
  uint32_t unchanged = 0;         // state-machine commands after which the drive was still in its state
  uint32_t setpoints = 0;         // set-points the drive acknowledged
  uint32_t setpoint_timeouts = 0; // set-points not acknowledged within timeout_ticks (sent again)
  uint32_t stray_bytes = 0;       // bytes received when none was expected
  uint32_t homings = 0;           // homings started on the drive (controlword bit 4's rising edge taken)
};

class Client {
 public:
  //! Checks and stores the configuration and starts afresh (the statusword is read first). False (the
  //! client stays silent: it sends nothing and reports a fault) when a value is not finite or out of range.
  bool init(const Config& c);
  //! Every value of a configuration within its range (what init() checks).
  static bool valid(const Config& c);
  //! The DCU's wishes, every main-loop pass: a target [rad] (within the DCU's limits already), the
  //! profile's velocity [rad/s] and acceleration [rad/s^2] limits (> 0), halt (true: stand, whatever the
  //! target). A value not finite or out of range: refused, counted, and the drive stands.
  void command(float target_rad, float velocity, float acceleration, bool halt);
  //! Bytes from the EPOS (the serial line).
  void receive(const uint8_t* bytes, size_t n);
  //! Up to cap bytes to send now; the rest stays queued for the next call.
  size_t transmit(uint8_t* out, size_t cap);
  //! One main-loop period: the timeouts, the polling, the retries.
  void tick();

  // what the DCU reads
  bool ready() const;           // operation enabled in profile position mode, no fault
  bool fault() const;           // the drive reports a fault, the link failed, or the drive refused a value
  bool target_reached() const;  // the drive reports the current target reached (not halted)
  float angle() const;          // the actual position [rad] (last read)
  uint16_t statusword() const { return sw_; }
  State state() const { return have_sw_ ? decode(sw_) : State::unknown; }
  //! Ask for a fault reset (the DCU's CLEAR): the link's and the refused value's latches are cleared at
  //! once; a fault of the drive is reset by the controlword's bit 7, and the drive enabled again.
  void reset_fault();
  //! Home the drive (see the top of this file). True: taken, homing_state() is homing until it ends.
  //! False, nothing changed, when a value is not finite or out of range (counted in refused_commands),
  //! when a fault is reported (reset it first), or while a homing is under way or being wound up.
  bool home(const Homing& h);
  HomingState homing_state() const { return hs_; }
  //! The DCU no longer wants the homing under way (its STOP): it ends aborted, the drive halted and back
  //! in profile position mode, whether or not it had started (a homing held by a halt before its start
  //! would otherwise wait for its time-out). Nothing when none is under way or it is being wound up.
  void cancel_homing();
  //! Config::require_homing changed in place (a new configuration that changes nothing else of the client's).
  void set_require_homing(bool r) { c_.require_homing = r; }
  //! The zero is the one homing set (and the drive still reports it referenced).
  bool homed() const { return hs_ == HomingState::homed; }

  // for the tests and the diagnostics
  bool link_fault() const { return link_fault_; }
  bool value_fault() const { return sdo_fault_; }
  uint32_t last_error() const { return last_error_; }  // the last nonzero error code the drive answered
  int32_t position_counts() const { return pos_; }
  int32_t target_counts() const { return sent_; }      // the last set-point the drive acknowledged
  bool halted() const { return cw_known_ && (cw_ & kCwHalt); }
  const Counters& counters() const { return n_; }

 private:
  enum class Link : uint8_t { idle, ready_ack, end_ack, answer_op, answer_len, answer_body, backoff };
  enum class Job : uint8_t {
    read_status, read_position, read_mode, write_mode, write_velocity, write_acceleration, write_deceleration,
    write_quick_stop, write_target, write_control, write_homing
  };
  enum class Why : uint8_t {
    machine, stand, setpoint, setpoint_clear, setpoint_done, reset_low, reset_edge, homing_low, homing_start, homing_stop
  };
  enum class Sp : uint8_t { none, target, ack };  // the set-point handshake: target written, waiting for ack
  // the homing: standing first, its objects written, the mode, the start, running, then halted, and back
  // to profile position mode
  enum class Hm : uint8_t { none, stand, objects, mode, start, run, stop, back };

  bool halt_wanted() const { return !have_cmd_ || invalid_ || halt_cmd_; }
  int8_t mode_wanted() const { return hm_ >= Hm::mode && hm_ <= Hm::stop ? kHomingMode : kProfilePosition; }
  bool mode_ok() const { return mode_checked_ == mode_wanted(); }
  void next();
  void homing();
  void end_homing(HomingState result);
  void abort_homing();
  void poll();
  void read(uint16_t index, Job job);
  void write(uint16_t index, uint32_t value, Job job, uint8_t subindex = 0);
  void control(uint16_t cw, Why why);
  void send();
  void take(uint8_t b);
  void answer();
  void done(uint32_t error, uint32_t value);
  void fail();
  void give_up();
  void crc_refused();
  void malformed();
  void refuse();
  void refused(uint32_t error);
  void latch_value_fault();
  void stand();
  void lost();
  void invalidate();
  void backoff(bool retry);
  void push(uint8_t b);

  Config c_{};
  bool ok_ = false;
  Counters n_{};
  // the link: the request outstanding and the answer coming in
  Link link_ = Link::idle;
  Frame req_{};
  uint32_t wrote_ = 0;     // a write's value
  Job job_ = Job::read_status;
  Why why_ = Why::machine;
  int attempt_ = 0;
  bool retry_ = false;
  bool heard_ = false;     // a byte received since the last tick()
  uint32_t age_ = 0;       // ticks since the request's last progress
  uint16_t rx_[kMaxFrameWords]{};
  uint8_t rx_len_ = 0;     // the answer's data words
  uint16_t rx_n_ = 0;      // the answer's bytes after its (Len - 1) byte
  static constexpr uint8_t kTxSize = 32;  // a power of two
  uint8_t tx_[kTxSize]{};
  uint8_t tx_head_ = 0, tx_tail_ = 0;
  // what the client knows of the drive
  uint16_t sw_ = 0;
  bool have_sw_ = false, sw_stale_ = true, pos_due_ = false;
  uint32_t sw_reads_ = 0;
  int32_t pos_ = 0;
  uint16_t cw_ = 0;
  bool cw_known_ = false;
  int8_t mode_sent_ = 0, mode_checked_ = 0;  // the mode last written, and the one the modes display showed
                                             // (0: none since the client last knew the drive)
  int mode_tries_ = 0;
  bool profile_known_ = false;
  uint32_t v_sent_ = 0, a_sent_ = 0, d_sent_ = 0, q_sent_ = 0;
  bool machine_pending_ = false, hold_ = false;
  State machine_from_ = State::unknown;
  uint32_t poll_age_ = 0;
  // the set-points
  Sp sp_ = Sp::none;
  int32_t sp_counts_ = 0, sent_ = 0;
  bool sent_valid_ = false;
  uint32_t sp_age_ = 0, sp_mark_ = 0, reached_mark_ = 0;
  // the DCU's wishes (the last valid ones)
  bool have_cmd_ = false, invalid_ = false, halt_cmd_ = true;
  int32_t want_ = 0;
  uint32_t v_rpm_ = 1, a_rpm_s_ = 1;
  // faults
  bool link_fault_ = false, sdo_fault_ = false, reset_ = false;
  uint32_t last_error_ = 0;
  // the homing: the request (in the drive's units), where it stands, its result once decided
  Hm hm_ = Hm::none;
  HomingState hs_ = HomingState::not_homed, hm_result_ = HomingState::homing;  // homing: not yet decided
  int8_t hm_method_ = 0;
  uint8_t hm_object_ = 0;  // the homing objects written so far
  uint32_t hm_v1_ = 1, hm_v2_ = 1, hm_a_ = 1, hm_timeout_ = 1, hm_age_ = 0, hm_mark_ = 0;
  int32_t hm_offset_ = 0;
};

}  // namespace dcu::epos
