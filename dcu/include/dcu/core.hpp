#pragma once
// The drive control unit's control core (Fig. 7): freestanding C++ for the STM32F407's Cortex-M4F.
// No heap, no exceptions, no I/O, no virtual calls; a fixed-rate step() over plain inputs and outputs.
// Templated on the scalar so the host can run the same code in double as a reference; the target
// builds it in float (single-precision FPU).
//
// Per link: position feedback with velocity feed-forward from the program, driving an H-bridge by duty
// and direction. The program is streamed: knots (the four lengths every knot_ticks ticks) arrive into a
// ring and the program's clock, an integer in 1/65536 tick, walks through them at a rate kappa in
// [0, 1]. Kappa falls as the worst link lags (contour control: the path is kept, the time stretches),
// ramps to 0 on a hold or a stop, and slows the clock towards the last knot held when the ring runs low.
// Safety inside the core, whatever it is sent: soft length limits, a speed limit, driver faults (the
// H-bridges' DIAG lines), sensor faults (a reading off the valid band, or a jump no rod can make), stall
// detection, a link watchdog, an emergency stop, turntable limits, and every configuration value and
// command checked before it is used. Each fault puts the drives in the safe state (duty 0 and brake: the
// self-locking screws hold; the turntable halted), latched until cleared, and discards the program.
//
// Calling context: every member is called from one context, the control interrupt (dcu::Unit queues
// what the main loop receives and hands it over at the start of a tick). See docs/drives.md.

#include <cstdint>

namespace dcu {

constexpr int kLinks = 4;
constexpr uint32_t kRing = 512;          // knots held on the unit (a power of two)
constexpr int kMaxChunk = 32;            // knots per append_knots() call (one KNOTS frame)
constexpr int kWindow = 64;              // past readings kept for the speed estimate and the mean
constexpr uint32_t kClockUnit = 65536;   // the program clock counts in 1/65536 tick

// status word (docs/protocol.md, section 3)
enum Status : uint32_t {
  kRunning = 1u << 0,        // a program is executing (its clock may advance; also holding, stopping)
  kDone = 1u << 1,           // the last move is complete; the unit holds its end
  kFaultLatched = 1u << 2,   // safe state: drives off and braked, turntable halted
  kFaultSensor = 1u << 3,
  kFaultStall = 1u << 4,
  kFaultDriver = 1u << 5,
  kFaultWatchdog = 1u << 6,
  kFaultEstop = 1u << 7,
  kLimitActive = 1u << 8,    // a soft limit or the speed limit is shaping a command (not a fault)
  kContourSlowed = 1u << 9,  // contour control is holding the program's clock back
  kHolding = 1u << 10,       // a hold is in force
  kStopping = 1u << 11,      // a stop is decelerating; the program is then discarded
  kStarved = 1u << 12,       // the ring runs low: the clock slows towards the last knot held
  kSession = 1u << 13,       // a host session is current (set by dcu::Unit)
  kFaultTurntable = 1u << 14,  // the turntable's controller reported a fault while it or a program was commanded
  kTurntableFault = 1u << 15,  // the turntable's controller reports a fault now (not latched by itself)
};
// bits 20, 21: a streamed program's lease (COMMAND op LEASE: a jog, a program its host must keep renewing)
constexpr uint32_t kLeased = 1u << 20;   // the program runs under a lease
constexpr uint32_t kLapsed = 1u << 21;   // its lease lapsed: stopped at rest (not a fault), the program discarded
// bit 22: the unit has no configuration (dcu::Unit): its drives are off, it takes CONFIG and STATE only
constexpr uint32_t kUnconfigured = 1u << 22;
// bits 23..25 (protocol 1.2): the turntable's homing, a Homing code (COMMAND op HOME)
constexpr uint32_t kHomingShift = 23, kHomingMask = 7u << kHomingShift;
//! How the turntable's homing stands (status bits 23..25; the unit's EPOS client reports it).
enum class Homing : uint8_t {
  none = 0,    // the unit has no turntable controller that homes (HOME refused `state`)
  not_homed,   // none since the controller started, or it no longer reports its position referenced
  homing,      // a HOME taken and under way
  homed,       // the zero set by the last homing, the controller reporting its position referenced
  error,       // the controller reported a homing error
  timed_out,   // not homed within HOME's time-out (a switch never found)
  aborted      // interrupted: STOP, RELEASE, a fault, a value the controller refused
};
constexpr uint8_t kHomingCodes = 7;
const char* homing_name(Homing h);
// bits 26..27 (protocol 1.2): a rod's end search (COMMAND op SEEK), a Seek code
constexpr uint32_t kSeekShift = 26, kSeekMask = 3u << kSeekShift;
//! How the last end search stands (status bits 26..27).
enum class Seek : uint8_t {
  none = 0,  // none since the unit started
  seeking,   // a SEEK under way: its rod driven at its duty, the others braked
  reached,   // it ended where it was to: against the rod's end (it stood there), or back inside the soft limits
  ended      // it ended otherwise: its time-out, STOP, RELEASE, a fault
};
const char* seek_name(Seek s);
//! The homing's and the end search's codes a status word carries (bits 23..25, 26..27).
inline Homing homing_of(uint32_t status) { return static_cast<Homing>((status & kHomingMask) >> kHomingShift); }
inline Seek seek_of(uint32_t status) { return static_cast<Seek>((status & kSeekMask) >> kSeekShift); }
// SEEK: knot_ticks = the link (1..4) | kSeekInside (back inside its soft limits, not to its end)
constexpr uint16_t kSeekInside = 1u << 8;
constexpr float kSeekDutyMax = 0.25f;      // the largest duty a SEEK drives at
constexpr uint32_t kSeekTicksMax = 120000;  // the longest time-out a SEEK takes [ticks]
// HOME's methods (COMMAND knot_ticks), the EPOS's numbers (dcu::epos::HomingMethod)
constexpr uint16_t kHomeSwitchPositive = 23, kHomeSwitchNegative = 27, kHomeCurrent = 35;
constexpr uint32_t kFaultBits = kFaultLatched | kFaultSensor | kFaultStall | kFaultDriver | kFaultWatchdog | kFaultEstop | kFaultTurntable;
constexpr uint32_t kFaultLinkShift = 16;  // bits 16..19: the links whose fault is latched

enum class Op : uint8_t { state = 1, hold, resume, stop, estop, clear, turntable, begin, start, release, lease, configure, home, seek };
enum class Result : uint8_t { ok = 0, state, value, range, fault, program, start, gap, limits, speed, full, op, stale, late, busy, unhomed };
const char* result_name(Result r);
const char* op_name(Op o);

template <class S>
struct Config {
  S rate_hz = 1000;                 // step() rate [Hz]
  S l_min[kLinks]{}, l_max[kLinks]{};  // the rods' length ranges [m]
  S soft_margin = S(0.002);         // soft limits this far inside the ranges [m]
  S v_nominal = S(0.065);           // rod speed at full duty, unloaded [m/s]
  S v_loaded = S(0.045);            // rod speed at full duty under the rated load, the most a plan may
                                    // ask of a rod (the stall check's expectation) [m/s]
  S v_limit = S(0.065);             // commanded rod speed never above this (<= v_nominal) [m/s]
  S kp = S(8);                      // position gain [1/s]
  bool contour = true;              // false: the clock ignores the lag (independent loops)
  S contour_e0 = S(0.001);          // lag [m] where the program's clock starts slowing
  S contour_e1 = S(0.006);          // lag [m] where it stops
  S done_tolerance = S(0.001);      // a move's end is reached within this [m]
  S start_tolerance = S(0.003);     // START: the clock's knot this close to every measured length [m]
  S ramp_time = S(0.25);            // hold and resume: the clock's rate ramps over this [s]
  S starve_time = S(0.1);           // the ring's slow-down: kappa = (program time left) / this [s]
  uint16_t knot_ticks_min = 1, knot_ticks_max = 1000;  // allowed knot spacing [ticks]
  uint16_t telemetry_ticks = 10;    // a telemetry sample every this many ticks
  // sensors: l = adc_l0[i] + counts * adc_scale[i]; valid counts [adc_valid_min, adc_valid_max]
  S adc_l0[kLinks]{}, adc_scale[kLinks]{};
  uint16_t adc_valid_min = 40, adc_valid_max = 4055;
  S jump_max = S(0.004);            // a reading this far from the last one is a sensor fault [m]
  int speed_window = 50;            // the measured mean (STATE): over this many readings (< kWindow)
  int slope_window = 32;            // the measured speed: the least-squares slope of this many readings
                                    // (2 .. kWindow - 1)
  S stall_duty = S(0.3);            // stall: a duty at least this ...
  S stall_fraction = S(0.5);        // ... and the rod slower along its direction than this fraction of
                                    // what the duty gives under the rated load (duty * v_loaded) ...
  S stall_time = S(0.05);           // ... for this long (a leaky count) [s]
  S hold_time = S(0.5);             // contour control holding the clock this long: the laggard stalled [s]
  S settle_time = S(1.0);           // a move's end not reached within this of its last knot: the farthest
                                    // rod cannot get there (a stall) [s]
  uint32_t watchdog_steps = 100;    // no accepted frame (host counter unchanged) this many steps: fault
  S lease_ramp_time = S(0.05);      // a lapsed lease: the clock's rate falls from 1 to 0 over this [s]
  uint16_t lease_ticks_max = 1000;  // the longest lease one LEASE grants [ticks]
  S turntable_min = S(-3.1), turntable_max = S(3.1);  // turntable angle limits [rad]
  S turntable_velocity = S(0.5), turntable_acceleration = S(1.0);  // profile limits [rad/s, rad/s^2]
  bool home_required = false;       // TURNTABLE refused `unhomed` until the turntable is homed
  S home_switch_speed = 0;          // HOME: the search for the switch [rad/s] (0: no homing on a switch)
  S home_zero_speed = 0;            // HOME: the search for the zero at the switch's edge [rad/s] (0: the same)
};

template <class S>
struct Inputs {
  uint16_t adc[kLinks]{};           // potentiometer readings, 12-bit
  bool diag_fault[kLinks]{};        // H-bridge DIAG lines (true: the bridge reports a fault)
  uint32_t host_counter = 0;        // frames accepted from the host (the link watchdog's input)
  S turntable_angle = 0;            // the position controller's actual position [rad]
  bool turntable_fault = false;     // the position controller (or its link) reports a fault
  uint8_t turntable_homing = 0;     // its homing (a Homing code; 0: it cannot home)
  uint32_t turntable_home_taken = 0;  // the last HOME (Outputs::turntable_home) the controller took
};

template <class S>
struct Command {
  Op op = Op::state;
  uint16_t knot_ticks = 0;          // BEGIN; LEASE: the lease [ticks]
  uint32_t program = 0;             // BEGIN, START
  S value = 0;                      // TURNTABLE [rad]; HOME: the home position's angle [rad]
};

//! One telemetry sample: the means and states over telemetry_ticks ticks.
template <class S>
struct Sample {
  uint32_t seq = 0;                 // from 1
  uint64_t tick = 0;                // the tick at its end
  uint32_t status = 0, program = 0;
  uint64_t clock = 0;               // program clock [1/65536 tick]
  S kappa = 0;
  S measured[kLinks]{};             // mean of the interval's readings [m]
  S reference[kLinks]{};            // [m]
  S duty[kLinks]{};                 // signed: > 0 extends, < 0 retracts
  S turntable = 0, turntable_target = 0;
  uint16_t ring = 0, moves = 0;
};

template <class S>
struct Outputs {
  S duty[kLinks]{};                 // PWM duty in [0, 1]
  bool in_a[kLinks]{}, in_b[kLinks]{};  // VNH3SP30 inputs: (1,0) extend, (0,1) retract, (0,0) brake
  S turntable_target = 0;           // to the position controller, within its limits [rad]
  S turntable_velocity = 0, turntable_acceleration = 0;
  bool turntable_halt = true;
  // a homing: the HOMEs taken (a count; a new one is a request), its method, time-out and home angle;
  // turntable_homing while the core waits for the controller to finish it (the halt is then released)
  uint32_t turntable_home = 0;
  bool turntable_homing = false;
  int seek_link = 0;                // the rod an end search (SEEK) drives now (1..4), or 0 (none)
  uint16_t home_method = 0;
  uint32_t home_timeout_ticks = 0;
  S home_offset = 0;
  uint32_t status = 0;
  uint64_t clock = 0;               // the program's clock [1/65536 tick]
  S kappa = 0;
  S length[kLinks]{};               // measured lengths [m]
  S reference[kLinks]{};            // the program's lengths at the clock [m]
  S feed[kLinks]{};                 // the program's speed fed forward (its rate at the clock times kappa) [m/s]
  bool sample_ready = false;        // a telemetry sample completed at this step
  Sample<S> sample;
};

template <class S>
class Core {
 public:
  //! Every value of a configuration finite and within its range (what init() checks).
  static bool valid(const Config<S>& c);
  //! Checks and stores the configuration; false (nothing changed) when a value is not finite or out of
  //! its range.
  bool init(const Config<S>& c);
  //! A new configuration for a core that runs (CONFIG, docs/protocol.md section 5.10): refused `state`
  //! while a program is loaded or a chunk of knots is being taken, `value` when not valid(); else it
  //! takes effect at the next step, the tick, the telemetry's numbering and the latched faults kept, the
  //! sensors' history begun afresh (the map from counts to length may have changed).
  Result reconfigure(const Config<S>& c);
  //! Back to no configuration: every step's outputs the safe state, every command but STATE refused.
  void forget() {
    ready_ = false;
    status_ = 0;
    program_ = 0;
    chunk_ = Chunk{};
  }
  //! One command (docs/protocol.md, section 4.1). Nothing of a refused command is applied.
  Result command(const Command<S>& c);
  //! Knots first .. first + count - 1 of `program` (count <= kMaxChunk, 4 lengths each); `end_of_move`
  //! marks the last as a move's end. Applied whole or not at all.
  Result append_knots(uint32_t program, uint32_t first, const S* knots, int count, bool end_of_move, uint8_t epoch = 0,
                      bool splice = false);
  //! The same in parts, for the control interrupt's budget (dcu::Unit takes a few knots a tick):
  //! take_knots() checks the chunk's header and starts it (*done when there is nothing new in it);
  //! feed_knots() checks up to `max` more knots and writes them beyond the ring's head, and commits the
  //! chunk (the head moves, *done) once all are in. Any refusal takes nothing. `knots` must stay valid
  //! until the chunk is done or refused.
  //! `epoch`: the splices of the program the chunk was sent after (a chunk of another is stale);
  //! `splice`: the chunk replaces the program's knots from `first` on (docs/protocol.md, KNOTS' splice),
  //! its epoch the program's next. A splice is checked whole, then taken in one step, if the clock has
  //! still not reached knot first - 1 (else late, nothing changed).
  Result take_knots(uint32_t program, uint32_t first, const S* knots, int count, bool end_of_move, bool* done,
                    uint8_t epoch = 0, bool splice = false);
  Result feed_knots(int max, bool* done);
  //! One control period: every field of `out` is written (`sample` only when sample_ready).
  void step(const Inputs<S>& in, Outputs<S>& out);
  Outputs<S> step(const Inputs<S>& in) {
    Outputs<S> out{};
    step(in, out);
    return out;
  }

  uint32_t status() const { return status_; }
  uint64_t tick() const { return tick_; }
  uint32_t program() const { return program_; }
  uint64_t clock() const { return uint64_t(knot_) * knot_units_ + within_; }
  uint32_t next_knot() const { return head_; }   // the next knot index the program takes
  uint32_t tail_knot() const { return knot_; }   // the knot the clock is in
  uint32_t ring_fill() const { return program_ ? head_ - knot_ : 0; }
  uint32_t ring_free() const { return kRing - ring_fill(); }
  uint8_t epoch() const { return epoch_; }        // the running program's splices (mod 255, from 1)
  uint16_t moves() const { return moves_; }
  uint32_t sample_seq() const { return sample_seq_; }
  //! The next step makes a telemetry sample (or may: a program's start begins a fresh interval).
  bool sample_due() const { return sum_n_ + 1 >= c_.telemetry_ticks; }
  const S* measured() const { return l_prev_; }
  void measured_mean(S out[kLinks]) const;
  //! The rods' measured speeds (the slope over slope_window readings; 0 until that many) [m/s].
  const S* measured_speed() const { return speed_; }
  const S* reference() const { return ref_; }
  S turntable_angle() const { return turntable_angle_; }
  S turntable_target() const { return turntable_target_; }
  const Config<S>& config() const { return c_; }

 private:
  S knot(uint32_t k, int i) const { return knots_[k & (kRing - 1)][i]; }
  void references(S ref[kLinks], S rate[kLinks]) const;
  void trip(uint32_t bit, int link);
  void discard();
  // command()'s START, HOME and SEEK (defined in core.cpp, for command() alone); running, fault:
  // the status's bits when the command came
  inline Result command_start(const Command<S>& c, bool running, bool fault);
  inline Result command_home(const Command<S>& c, bool running, bool fault);
  inline Result command_seek(const Command<S>& c, bool running, bool fault);
  // step()'s phases, in a tick's order (defined in core.cpp, for step() alone): the lengths and
  // the sensors' and bridges' checks; the turntable's controller and the homing; the readings' window and
  // the speeds; the host's watchdog; the program's clock (its rate, a move's end, its advance); the
  // control law and the duties (the end search's rod by seek_speed); the turntable's and the status'
  // outputs; the safe state and the tick's outputs; the telemetry. l, ref, rate: the tick's measured
  // lengths and the program's lengths and rates, per rod (index 0..3).
  inline void read_sensors(const Inputs<S>& in, Outputs<S>& out, S (&l)[kLinks]);
  inline void read_turntable(const Inputs<S>& in);
  inline void push_readings(const Inputs<S>& in);
  inline void watch_host(const Inputs<S>& in);
  inline S clock_rate(const S (&l)[kLinks], int& laggard);
  inline void settle(const S (&l)[kLinks], int laggard);
  inline void advance_clock(S kappa);
  inline S seek_speed(int i, S l);
  inline void drive(const S (&l)[kLinks], const S (&ref)[kLinks], const S (&rate)[kLinks], S kappa, bool start_tick,
                    Outputs<S>& out);
  inline void turntable_outputs(Outputs<S>& out);
  inline void finish_outputs(const S (&ref)[kLinks], S& kappa, Outputs<S>& out);
  inline void telemetry(const S (&l)[kLinks], const S (&ref)[kLinks], S kappa, bool start_tick,
                        Outputs<S>& out);

  Config<S> c_{};
  bool ready_ = false;
  uint32_t status_ = 0;
  uint64_t tick_ = 0;
  S dt_ = 0;
  // the program: knots [knot_, head_) in the ring; the clock at knot_ + within_ / knot_units_
  S knots_[kRing][kLinks]{};
  bool end_[kRing]{};
  uint32_t program_ = 0, head_ = 0, knot_ = 0, within_ = 0, knot_units_ = kClockUnit;
  uint16_t knot_ticks_ = 1, moves_ = 0;
  bool starting_ = false, settling_ = false;
  S kappa_hold_ = 1, kappa_ring_ = 1, kappa_ = 0;
  S ref_[kLinks]{};
  // sensors and rods: the last kWindow readings in counts, and over them the running sums (exact, in
  // integers) of the mean's window and of the slope's (sum of x, sum of age * x)
  S l_prev_[kLinks]{}, speed_[kLinks]{}, stall_for_[kLinks]{};
  uint16_t hist_[kWindow][kLinks]{};
  uint32_t hist_n_ = 0, hist_at_ = 0;
  int32_t sum_mean_[kLinks]{}, sum_x_[kLinks]{}, sum_jx_[kLinks]{};
  bool have_prev_ = false;
  // constants of the configuration, worked out once
  S lo_[kLinks]{}, hi_[kLinks]{};   // the soft limits
  S speed_k_[kLinks]{};             // the slope's integer form to m/s
  S inv_v_nominal_ = 0, stall_k_ = 0, ramp_ = 0, inv_contour_ = 0, starve_units_ = 0, lease_ramp_ = 0;
  int32_t slope_n_ = 0, slope_sj_ = 0;
  S held_for_ = 0, settling_for_ = 0;
  // the link watchdog
  uint32_t last_counter_ = 0, counter_age_ = 0;
  bool armed_ = false, releasing_ = false;
  // the program's lease: ticks left, counted down while it runs
  uint32_t lease_left_ = 0;
  // the turntable
  bool turntable_set_ = false, turntable_fault_ = false;
  S turntable_target_ = 0, turntable_angle_ = 0;
  // the homing: the core's request under way, the HOMEs taken, the last one's values; the controller's state
  bool homing_ = false;
  uint32_t home_seq_ = 0, home_timeout_ = 0;
  uint16_t home_method_ = 0;
  S home_offset_ = 0;
  uint8_t homing_in_ = 0;
  // the end search: its state, rod (an index 0..3), mode, signed duty, ticks left and run, and how long
  // the rod was slow
  Seek seek_ = Seek::none;
  int seek_link_ = 0;
  bool seek_inside_ = false;
  S seek_duty_ = 0, seek_slow_ = 0;
  uint32_t seek_left_ = 0, seek_age_ = 0;
  int seek_wide_ = -1;  // the rod (index 0..3, -1: none) of the last SEEK, read in the wide band until a program starts
  bool seeking() const { return seek_ == Seek::seeking; }
  // a homing under way: the core's request, or the controller's, still winding one up
  bool homing_now() const { return homing_ || homing_in_ == uint8_t(Homing::homing); }
  // a chunk of knots being taken: its new knots src[0..n), j of them checked and written
  struct Chunk {
    bool active = false, end = false, splice = false;
    uint32_t program = 0, head = 0, n = 0, j = 0;
    uint32_t at = 0;  // where its knots go: the head, or a splice's first
    const S* src = nullptr;
  } chunk_;
  uint8_t epoch_ = 0;  // the program's splices
  // telemetry
  S sum_[kLinks]{};
  int sum_n_ = 0;
  uint32_t sample_seq_ = 0;
};

}  // namespace dcu
