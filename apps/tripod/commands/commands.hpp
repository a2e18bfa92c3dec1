#pragma once
// The tool's commands, one file each in this folder: each makes its Command (command.hpp). main.cpp
// lists them in its table, in the order --help shows them.

#include "command.hpp"
#include "../cli_util.hpp"

namespace tripod::cli {

struct ClientArgs;
//! --station and --token-file, which every client of the station takes
void add_client_options(CLI::App& s, ClientArgs& c);

std::unique_ptr<Command> make_robot_command();
std::unique_ptr<Command> make_ik_command();
std::unique_ptr<Command> make_fk_command();
std::unique_ptr<Command> make_position_command();
std::unique_ptr<Command> make_workspace_command();
std::unique_ptr<Command> make_identify_command();
std::unique_ptr<Command> make_plan_command();
std::unique_ptr<Command> make_dynamics_command();
std::unique_ptr<Command> make_export_command();
std::unique_ptr<Command> make_simulate_command();
std::unique_ptr<Command> make_report_command();
std::unique_ptr<Command> make_demo_command();
std::unique_ptr<Command> make_calibrate_command();
std::unique_ptr<Command> make_keygen_command();
std::unique_ptr<Command> make_key_record_command();
std::unique_ptr<Command> make_dcu_sim_command();
std::unique_ptr<Command> make_run_command();
std::unique_ptr<Command> make_pil_command();
std::unique_ptr<Command> make_dcu_command();
std::unique_ptr<Command> make_station_command();
std::unique_ptr<Command> make_move_command();
std::unique_ptr<Command> make_go_command();
std::unique_ptr<Command> make_hold_command();
std::unique_ptr<Command> make_resume_command();
std::unique_ptr<Command> make_stop_command();
std::unique_ptr<Command> make_estop_command();
std::unique_ptr<Command> make_clear_command();
std::unique_ptr<Command> make_home_command();
std::unique_ptr<Command> make_status_command();
std::unique_ptr<Command> make_teach_command();
std::unique_ptr<Command> make_points_command();
std::unique_ptr<Command> make_jog_command();
std::unique_ptr<Command> make_program_command();
std::unique_ptr<Command> make_log_command();

//! "within every limit", or the limits past; and a singular pose's measure (ik, fk)
std::string limits_text(const std::vector<Violation>& vs, const Singularity& s);

}  // namespace tripod::cli
