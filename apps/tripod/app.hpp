#pragma once
// The tool's shared pieces: global options, loading, printing, and the readable and JSON forms of
// results. Commands are in main.cpp, the main job in demo.cpp.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_util.hpp"
#include "tripod/planner.hpp"
#include "tripod/workspace.hpp"

namespace YAML {
class Node;
}

namespace tripod::cli {

//! Where the default robot file is, looked up at run time: share/tripod/config/paper.yaml beside the
//! running tool's bin/ (an installed prefix, or a build tree), else, for the tool in its own build tree,
//! the source tree's config/paper.yaml; empty when neither exists.
std::string default_robot_file();
//! The places default_robot_file() looks, in its order.
std::vector<std::string> default_robot_file_candidates();

struct Globals {
  std::string config = default_robot_file();  //!< --config; empty when no default was found
  bool json = false;
  bool no_hinge_limits = false;
  std::string command_line;  //!< the whole command line as given (for reports: it reproduces them)
};

// the robot file, validated, with --no-hinge-limits applied
Robot load(const Globals& g);
// the JSON object with --json, else the text
void emit(const Globals& g, const nlohmann::json& j, const std::string& text);
// progress on a terminal only
Progress terminal_progress(const char* what);

std::string vec(const Vec3& v);
std::string lens(const Lengths& l);
std::string list_violations(const std::vector<Violation>& vs, const char* indent);
Lengths to_lengths(const std::vector<double>& v);
// --T SECONDS|auto: nullopt for auto
std::optional<double> parse_duration(const std::string& text, Law law);
// --payload KG, none when not given
double parse_payload(const std::string& text);
// --hold-fraction F in (0, 1], which needs --hold-forces
double parse_hold_fraction(const std::string& text, bool hold_forces);

nlohmann::json robot_json(const Robot& r, const VolumeResult& vr);
std::string robot_text(const Robot& r, const VolumeResult& vr);
nlohmann::json plan_json(const Plan& p);
std::string plan_text(const Plan& p);

// tripod demo: the robot, its service area, the section 8 experiment and its closed loop
int run_demo(const Globals& g, const std::string& out_dir);
//! A robot file `to` made from `from` by `edit` (yaml-cpp re-emits it: its comments are lost; a line
//! says what wrote it), written whole only when it loads as a robot (calibrate.cpp). Throws RunError.
void write_robot_file(const std::string& from, const std::string& to, const std::string& by, const std::function<void(YAML::Node&)>& edit);
//! tripod calibrate --points FILE [--out FILE | --in-place] (calibrate.cpp)


}  // namespace tripod::cli
