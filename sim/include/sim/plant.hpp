#pragma once
// Plant models of the drives (docs/drives.md): the linear actuator, its H-bridge, its potentiometer and
// ADC, and the turntable under its position controller.

#include <cstdint>
#include <random>

namespace sim {

// SKF CAHB-21 class linear actuator: 24 V brushed motor through a self-locking screw.
struct ActuatorParams {
  double speed_unloaded = 0.065;   // [m/s] at full duty
  double speed_full_load = 0.045;  // [m/s] at force_rated, against the load
  double force_rated = 2300;       // [N]
  double force_stall = 3000;       // [N] against the motion: the overload clutch slips, the rod stops
  double tau = 0.02;               // speed lag [s] (motor and screw)
  double current_noload = 1.5;     // [A] at full duty
  double current_rated = 8.0;      // [A] at force_rated
  double current_locked = 34.0;    // [A] rotor locked at full duty (24 V over the winding)
  double l_min = 0, l_max = 1;     // end stops [m]
};

struct Actuator {
  ActuatorParams p;
  double l = 0, v = 0;             // rod length [m], rate [m/s]
  double current = 0;              // motor current [A]
  bool stalled = false;
  // u in [-1, 1]: the bridge's output (duty with sign); F: the force the rod must exert along the link
  // (> 0 pushing), from the mechanism. Self-locking: with u = 0 the rod holds whatever the load.
  void step(double u, double F, double h);
};

// ST VNH3SP30 class full bridge: IN_A / IN_B set direction or brake, PWM on the duty; 30 A current limit
// and thermal shutdown, latched and reported on DIAG until both inputs go low.
struct HBridge {
  double current_limit = 30.0;     // [A]
  double trip_time = 0.001;        // over the limit this long: shutdown [s]
  bool fault = false;              // DIAG asserted
  double over_for = 0;
  // the output fraction of the supply, in [-1, 1]
  double output(double duty, bool in_a, bool in_b) const;
  void update(bool in_a, bool in_b, double current, double h);
};

// The actuator's potentiometer read by a 12-bit ADC: counts = (l - l0) / scale, with noise and
// quantisation; a wire fault pins the reading to a rail.
struct Sensor {
  double l0 = 0, scale = 1;        // l = l0 + counts * scale
  double noise_counts = 0.7;       // standard deviation [counts] (near-Gaussian: a sum of four uniforms)
  enum class Wire { ok, open, short_to_supply } wire = Wire::ok;
  uint16_t read(double l, std::mt19937_64& rng) const;
};

// The turntable servo under its position controller in profile position mode.
struct Platform {
  double angle = 0, rate = 0;      // [rad], [rad/s]
  void step(double target, double v_max, double a_max, bool halt, double h);
  bool target_reached(double target) const;
};

}  // namespace sim
