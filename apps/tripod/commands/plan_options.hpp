#pragma once
// The options a move is planned with, shared by plan, simulate, run and pil: declared by each command
// (their help differs), parsed and checked here, once. And the simulated machine's options shared by
// simulate and dcu-sim: --seed, --fault, --slow.

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "../app.hpp"
#include "sim/rig.hpp"

namespace tripod::cli {

//! A planned move's options as given (empty: not given). A command without one of them leaves it at
//! its default.
struct PlanArgs {
  std::string law = "link-sine", phi_law = "positioning", mu, T = "auto", payload, dt = "0.01", hold_fraction;
  bool hold_forces = false;
  const CLI::Option* phi_law_option = nullptr;  //!< set where the command has --phi-law: was it given
  bool has_dt = false;                          //!< the command has --dt (T / dt is then bounded here)
};

//! --law with its four laws and its default shown
CLI::Option* add_law_option(CLI::App& s, std::string& law);
//! --phi-law with its two tilt laws, recorded in a.phi_law_option
CLI::Option* add_phi_law_option(CLI::App& s, PlanArgs& a, const char* description);

//! The PlanOptions of `a`, every rule checked once: --phi-law only with a line law, --mu only with
//! --phi-law eq17 (its range is the planner's: eq17_end_tilt), --T a duration or auto (none for the
//! fastest law), --payload, --dt and T / dt, --hold-fraction with --hold-forces. Throws UsageError.
PlanOptions parse_plan_options(const PlanArgs& a);
//! --hold-forces and --hold-fraction, as plan, simulate and run declare them.
void add_hold_options(CLI::App& s, PlanArgs& a);

//! --seed: a whole number >= 0
unsigned parse_seed(const std::string& text);
//! --fault KIND[:LINK]@T, each; `usage` is what the error says is expected. No blank anywhere.
std::vector<sim::Fault> parse_faults(const std::vector<std::string>& given, const std::string& usage);
//! --slow LINK:NEWTONS, each: that rod's extra load [N] set in extra_load
void parse_slow(const std::vector<std::string>& given, double (&extra_load)[4]);

}  // namespace tripod::cli
