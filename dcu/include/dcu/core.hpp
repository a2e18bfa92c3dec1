#pragma once
// The drive control unit's control core (Fig. 7): freestanding C++ for the STM32F407's Cortex-M4F.
// No heap, no exceptions, no I/O, no virtual calls; a fixed-rate step() over plain inputs and outputs.
// Templated on the scalar so the host can run the same code in double as a reference; the target
// builds it in float (single-precision FPU).
//
// Per link: position feedback with velocity feed-forward from the program, driving an H-bridge by duty
// and direction. Contour control: the program's clock advances at a rate kappa in [0, 1] that falls as
// the worst link lags, so the links stay on the planned path together (the path is kept, the time
// stretches). Safety inside the core, whatever it is sent: soft length limits, a speed limit, driver
// faults (the H-bridge's DIAG lines), sensor faults (an ADC reading off the valid band, or a jump no rod
// can make), stall detection, a command watchdog. Each fault puts the drives in a defined safe state
// (duty 0 and brake: the self-locking screws hold; platform halted), latched until cleared, and is
// reported in the status word.

#include <cstdint>

namespace dcu {

constexpr int kLinks = 4;
constexpr int kProgramCapacity = 2048;  // program knots held on the unit (4 floats each: 32 KB)
constexpr int kWindow = 64;             // past lengths kept for the speed estimate

// status word
enum Status : uint32_t {
  kRunning = 1u << 0,        // a program is being executed
  kDone = 1u << 1,           // the program's clock reached its end and every link is in tolerance
  kFaultLatched = 1u << 2,   // safe state: drives off and braked, platform halted
  kFaultSensor = 1u << 3,
  kFaultStall = 1u << 4,
  kFaultDriver = 1u << 5,
  kFaultWatchdog = 1u << 6,
  kFaultProgram = 1u << 7,   // a program outside the soft limits or the speed limit was refused
  kLimitActive = 1u << 8,    // a soft limit or the speed limit is shaping a command (not a fault)
  kContourSlowed = 1u << 9,  // contour control is holding the program's clock back
};
constexpr uint32_t kFaultLinkShift = 16;  // bits 16..19: the links whose fault is latched

template <class S>
struct Config {
  S rate_hz = 1000;                 // step() rate [Hz]
  S l_min[kLinks]{}, l_max[kLinks]{};  // the rods' length ranges [m]
  S soft_margin = S(0.002);         // soft limits this far inside the ranges [m]
  S v_nominal = S(0.065);           // rod speed at full duty, unloaded [m/s]
  S v_limit = S(0.065);             // commanded rod speed never above this [m/s]
  S kp = S(8);                      // position gain [1/s]
  bool contour = true;              // false: independent loops on the wall clock
  S contour_e0 = S(0.001);          // lag [m] where the program's clock starts slowing
  S contour_e1 = S(0.006);          // lag [m] where it stops
  S done_tolerance = S(0.001);      // [m]
  // sensors: l = adc_l0[i] + counts * adc_scale[i]; valid counts [adc_valid_min, adc_valid_max]
  S adc_l0[kLinks]{}, adc_scale[kLinks]{};
  uint16_t adc_valid_min = 40, adc_valid_max = 4055;
  S jump_max = S(0.004);            // a reading this far from the last one is a sensor fault [m]
  int speed_window = 50;            // measured speed: the change over this many steps (<= kWindow)
  S stall_duty = S(0.3);            // stall: duty above this ...
  S stall_fraction = S(0.25);       // ... and speed below this fraction of duty * v_nominal ...
  S stall_time = S(0.25);           // ... for this long [s]
  S hold_time = S(0.5);             // contour control holding the clock this long: the laggard stalled [s]
  uint32_t watchdog_steps = 100;    // host counter unchanged this many steps: watchdog fault
  S platform_min = S(-3.1), platform_max = S(3.1);  // turntable angle limits [rad]
  S platform_velocity = S(0.5), platform_acceleration = S(1.0);  // profile limits [rad/s, rad/s^2]
};

template <class S>
struct Inputs {
  uint16_t adc[kLinks]{};           // potentiometer readings, 12-bit
  bool diag_fault[kLinks]{};        // H-bridge DIAG lines (true: the bridge reports a fault)
  uint32_t host_counter = 0;        // incremented by the host with every command frame
  bool start = false;               // start the loaded program
  bool clear_faults = false;        // clear the latch (faults whose cause persists trip again)
  S platform_target = 0;            // turntable angle set-point [rad]
};

template <class S>
struct Outputs {
  S duty[kLinks]{};                 // PWM duty in [0, 1]
  bool in_a[kLinks]{}, in_b[kLinks]{};  // VNH3SP30 inputs: (1,0) extend, (0,1) retract, (0,0) brake
  S platform_target = 0;            // to the position controller, within its limits [rad]
  S platform_velocity = 0, platform_acceleration = 0;
  bool platform_halt = false;
  uint32_t status = 0;
  S progress = 0;                   // the program's clock [s]
  S length[kLinks]{};               // measured lengths [m]
};

template <class S>
class Core {
 public:
  // Checks and stores the configuration; false (nothing changed) when it is inconsistent.
  bool init(const Config<S>& c);
  // Copies a program: `count` knots of 4 lengths each, `dt` [s] apart. Refused (false, kFaultProgram)
  // when a knot is outside the soft limits or a segment is faster than v_limit.
  bool load_program(const S* knots, int count, S dt);
  // One control period.
  Outputs<S> step(const Inputs<S>& in);

  uint32_t status() const { return status_; }

 private:
  S reference(int link, S t, S* rate) const;
  void trip(uint32_t bit, int link);

  Config<S> c_{};
  S prog_[kProgramCapacity][kLinks]{};
  int count_ = 0;
  S prog_dt_ = 0;
  bool ready_ = false;
  uint32_t status_ = 0;
  S t_ = 0;                         // program clock
  S l_prev_[kLinks]{}, speed_[kLinks]{}, stall_for_[kLinks]{};
  S hist_[kWindow][kLinks]{};
  int hist_n_ = 0, hist_at_ = 0;
  bool have_prev_ = false;
  uint32_t last_counter_ = 0, counter_age_ = 0;
  S held_for_ = 0;
  bool seen_counter_ = false;
};

}  // namespace dcu
