#pragma once
// The visual report: one self-contained HTML page per run (plots and a 3D view of the tripod), from a
// run's output folder (`tripod report --from DIR`, `tripod demo`) or from a command's results in memory
// (`plan --report`, `simulate --report`). The page's script and style are the web/ bundle, built with
// the project and inlined into every page, so nothing is fetched when it is opened.

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/closed_loop.hpp"
#include "tripod/io/files.hpp"
#include "tripod/workspace.hpp"

namespace tripod::cli {

struct ReportParts {
  std::string title;                                      // the page's heading
  std::string source;                                     // what produced the data (a command, a folder)
  std::string command;                                    // the command of the run, if known
  std::vector<Section> sections;                          // Fig. 3
  Mesh mesh;                                              // the service area's boundary, for the 3D views
  std::vector<std::pair<std::string, io::Table>> laws;    // trajectory tables (kTrajectoryHeader), by name
  std::optional<io::Table> closed_loop;                   // Fig. 9: t, program_l1..4, measured_l1..4[, contour_error]
  std::string closed_loop_label;
  nlohmann::json plans;                                   // optional: plan_json() of each law (feasibility)
  std::string text;                                       // optional: the run's printed summary
  std::vector<std::string> notes;                         // what the page should say about its data
};

// Reads a run's output folder: every CSV with the trajectory header (a law, named by the file's stem),
// one with program and measured lengths (t,program_l1,...: the closed loop), section CSVs
// (curve,x,y,z), service_area.ply, run.json ({title, command, plans}: plan_json() of each law) and summary.txt. Other files are left alone and named in
// the notes. Throws RunError naming the file on a bad file, and when there is nothing to plot.
ReportParts report_parts_from_dir(const std::string& dir);

// Fills in what the folder lacked from the robot: sections z = 0 and x = 0, and the boundary mesh.
void complete_from_robot(const Robot& r, ReportParts& p);

// A closed-loop run's records as the Fig. 9 table (program and measured lengths, contour error) and as
// a trajectory table of what the mechanism did (the trajectory CSV's columns, and the turntable's yaw).
io::Table closed_loop_table(const std::vector<sim::SimRecord>& records);
io::Table measured_table(const std::vector<sim::SimRecord>& records);

struct Globals;
// tripod report --from DIR [--out FILE]: the robot from DIR/robot.yaml unless --config is given
int run_report(const Globals& g, bool config_given, const std::string& dir, std::string out);
//! tripod report --from-log FILE [--move N]: a move of a station's log, from its telemetry alone.
int run_report_from_log(const Globals& g, const std::string& file, const std::string& move, std::string out);

// Writes the page (to FILE.tmp, then renamed: never a partial page). Throws RunError when the web
// bundle is missing (build the project after scripts/install-deps.sh) or the file cannot be written.
// `vr`: the robot's service-area volume when the caller has it already (else computed here).
void write_report(const Robot& r, const ReportParts& p, const std::string& file, const VolumeResult* vr = nullptr);

// Where the web bundle is: $TRIPOD_REPORT_ASSETS, else share/tripod/report beside the tool's bin/.
std::string report_assets_dir();
// Throws RunError (build the project) unless the bundle is there: called before a command writes
// anything, so that a missing bundle does not leave half of a command's files behind.
void require_report_assets();

}  // namespace tripod::cli
