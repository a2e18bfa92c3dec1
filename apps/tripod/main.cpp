// tripod: the command-line tool. Each command is a file of its own in commands/ (its options, parsed,
// the library called, the answer printed); this table registers them, in the order --help lists them.
// The command line's edge (global options, unknown names, --help, exit codes) is dispatch.cpp.
#include <iterator>

#include "commands/commands.hpp"
#include "dispatch.hpp"

using namespace tripod::cli;

namespace {

const CommandEntry kCommands[] = {
    {"robot", "print the loaded, validated robot and what follows from it", make_robot_command},
    {"ik", "inverse kinematics: pose -> link lengths (eq. 1)", make_ik_command},
    {"fk", "forward kinematics: link lengths -> pose (eq. 2)", make_fk_command},
    {"position", "optimal positioning (eq. 4) from the current lengths to a target", make_position_command},
    {"workspace", "the service area (Fig. 3): volume, bounds, membership, mesh, sections", make_workspace_command},
    {"identify", "identify OB, OA (one reading) or all four parameters (several); --masses: m + m_G and m_A from telemetry", make_identify_command},
    {"plan", "plan one move: positioning, a law, the checks over the whole duration", make_plan_command},
    {"dynamics", "eq. 3: link forces from accelerations (--qdd) or accelerations from forces (--F)", make_dynamics_command},
    {"export", "the mechanism as a MuJoCo model (MJCF): --mjcf FILE", make_export_command},
    {"simulate", "run a planned move through host, DCU core, drives, mechanism and sensors", make_simulate_command},
    {"report", "the visual report (one HTML page) of a run's output folder, or of a move in a station's log", make_report_command},
    {"demo", "the main job: the paper's robot, its service area, and its section 8 experiment", make_demo_command},
    {"calibrate", "the rods' potentiometer maps: from lengths measured by hand, or from the rods' ends (docs/bring-up.md)", make_calibrate_command},
    {"keygen", "write a new 256-bit key for the host <-> DCU link (a file of mode 0600)", make_keygen_command},
    {"key-record", "write the key's record for the DCU's flash (scripts/flash.sh writes it at 0x080E0000)", make_key_record_command},
    {"dcu-sim", "the virtual DCU: the DCU's own code on the simulated machine, over UDP or a pseudo-terminal", make_dcu_sim_command},
    {"run", "the PC's control program: plan from the DCU's measured state, stream the program, supervise it", make_run_command},
    {"pil", "processor in the loop: the DCU firmware in QEMU with the plant, a move on it, the virtual DCU beside", make_pil_command},
    {"dcu", "one command to the DCU: status (looks without taking over), hold, resume, stop, estop, clear; configure (the robot file's configuration, kept by the DCU)", make_dcu_command},
    {"station", "the operator's station: one host that owns the DCU and serves clients (HTTP, WebSocket)", make_station_command},
    {"move", "through the station: plan from the measured state, preview, and run once accepted", make_move_command},
    {"go", "run a preview that tripod move made", make_go_command},
    {"hold", "through the station: hold the move at rest on its path (any client; never refused)", make_hold_command},
    {"resume", "through the station: resume the held move", make_resume_command},
    {"stop", "through the station: a controlled stop to rest; the move discarded, the unit ready", make_stop_command},
    {"estop", "through the station: the emergency stop (latches; tripod clear once safe)", make_estop_command},
    {"clear", "through the station: clear a latched fault", make_clear_command},
    {"home", "through the station: home the turntable (CiA 402 homing, the robot file's dcu.homing)", make_home_command},
    {"status", "through the station: the state in words, lengths, pose, the move, the link, the clients", make_status_command},
    {"teach", "through the station: store the measured pose as a taught point", make_teach_command},
    {"points", "through the station: the taught points", make_points_command},
    {"jog", "through the station: jog a rod, the gripper, the tilt or the turntable while confirmed", make_jog_command},
    {"program", "through the station: run a sequence of taught points", make_program_command},
    {"log", "the station's logs: list [DIR], show FILE, export FILE --csv OUT", make_log_command},
};

}  // namespace

int main(int argc, char** argv) { return run_tool(argc, argv, kCommands, std::size(kCommands)); }
